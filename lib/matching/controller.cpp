// The controller's springs in closed form (critically damped, so a spring released at rest is
// halfway to its goal after one half-life) and the query it builds. See include/lmm/controller.h.
#include "lmm/controller.h"

#include <cmath>
#include <cstring>
#include "matching/vec3.h"

namespace lmm {
namespace {

using detail::add;
using detail::length;
using detail::scale;
using detail::sub;

constexpr Vec3 kForward{0.0f, 0.0f, 1.0f};

// Half the damping of a critically damped spring of half-life `halflife` seconds: released at
// rest, such a spring is at e^-u (1 + u) of its start after t = u / y, which is 1/2 at
// u = 1.67834699 (the reference's 4 ln 2 / halflife damping covers 60% there, not half).
float half_damping(float halflife) noexcept {
  constexpr float kHalfway = 1.67834699f;
  return kHalfway / (halflife + 1e-6f);
}

// The rotation about +y that faces world direction (x, z).
Quat facing(float x, float z) noexcept {
  const float angle = std::atan2(x, z);
  return Quat{std::cos(angle * 0.5f), 0.0f, std::sin(angle * 0.5f), 0.0f};
}

// The velocity spring's state `t` seconds on, toward desired velocity `goal`.
void velocity_spring(Vec3& p, Vec3& v, Vec3& a, const Vec3& goal, float halflife, float t) noexcept {
  const float y = half_damping(halflife), e = std::exp(-y * t);
  const Vec3 j0 = sub(v, goal);
  const Vec3 j1 = add(a, scale(j0, y));
  // p(t) = p + goal t + j0 / y + j1 / y^2 - e ((j0 + j1 t) / y + j1 / y^2)
  const Vec3 tail = add(scale(add(j0, scale(j1, t)), 1.0f / y), scale(j1, 1.0f / (y * y)));
  p = add(add(p, scale(goal, t)), sub(add(scale(j0, 1.0f / y), scale(j1, 1.0f / (y * y))), scale(tail, e)));
  v = add(scale(add(j0, scale(j1, t)), e), goal);
  a = scale(sub(a, scale(j1, y * t)), e);
}

// The rotation spring's state `t` seconds on, toward `goal`.
void rotation_spring(Quat& q, Vec3& w, const Quat& goal, float halflife, float t) noexcept {
  const float y = half_damping(halflife), e = std::exp(-y * t);
  const Vec3 j0 = quat_to_rotation_vector(quat_mul(q, quat_conjugate(goal)));
  const Vec3 j1 = add(w, scale(j0, y));
  q = quat_normalised(quat_mul(quat_from_rotation_vector(scale(add(j0, scale(j1, t)), e)), goal));
  w = scale(sub(w, scale(j1, y * t)), e);
}

}  // namespace

float heading(const Quat& rotation) noexcept {
  const Vec3 f = quat_rotate(rotation, kForward);
  return std::atan2(f.x, f.z);
}

Desire desired(const PadInput& pad, const SimulationState& now, const ControllerSettings& s) noexcept {
  Vec3 stick{pad.stick_x, 0.0f, pad.stick_y};
  if (!std::isfinite(stick.x) || !std::isfinite(stick.z)) stick = Vec3{};
  const float n = length(stick);
  if (n > 1.0f) stick = scale(stick, 1.0f / n);
  // The speed depends on where the stick points relative to the facing: forward, side or back.
  const Quat& basis = now.rotation;
  Vec3 local = quat_rotate(quat_conjugate(basis), stick);
  local.x *= pad.run ? s.run_side : s.walk_side;
  local.z *= local.z > 0.0f ? (pad.run ? s.run_forward : s.walk_forward) : (pad.run ? s.run_back : s.walk_back);
  local.y = 0.0f;
  Desire d;
  d.velocity = n < s.dead_zone ? Vec3{} : quat_rotate(basis, local);
  if (pad.strafe && std::isfinite(pad.face_x) && std::isfinite(pad.face_y) &&
      pad.face_x * pad.face_x + pad.face_y * pad.face_y > 1e-6f) {
    d.rotation = facing(pad.face_x, pad.face_y);
  } else if (n >= s.dead_zone) {
    d.rotation = facing(d.velocity.x, d.velocity.z);
  } else {
    d.rotation = now.rotation;
  }
  return d;
}

void simulate(SimulationState& state, const Desire& desire, const ControllerSettings& s, float dt) noexcept {
  velocity_spring(state.position, state.velocity, state.acceleration, desire.velocity, s.velocity_halflife, dt);
  rotation_spring(state.rotation, state.angular_velocity, desire.rotation, s.rotation_halflife, dt);
}

Trajectory predict(const SimulationState& state, const Desire& desire, const ControllerSettings& s) noexcept {
  Trajectory t;
  for (std::size_t k = 0; k < kTrajectoryPoints; ++k) {
    SimulationState future = state;
    simulate(future, desire, s, float(kTrajectoryFrames[k]) / kTrajectoryRate);
    t.positions[k] = future.position;
    t.rotations[k] = future.rotation;
  }
  return t;
}

Status build_query(const Model& model, Span<const float> current, const Trajectory& trajectory,
                   const Vec3& root_position, const Quat& root_rotation, Span<float> query) {
  const Layout& layout = model.x_layout();
  if (current.size() != layout.size || query.size() != layout.size)
    return Status(ErrorCode::InvalidArgument, "build_query: current and query need " + std::to_string(layout.size) +
                                                  " values (the model's feature size)");
  const Segment* pos = layout.find("trajectory_position");
  const Segment* dir = layout.find("trajectory_direction");
  if (!pos || !dir || pos->size != 2 * kTrajectoryPoints || dir->size != 2 * kTrajectoryPoints)
    return Status(ErrorCode::InvalidArgument,
                  "build_query: the model's x layout has no trajectory_position and trajectory_direction of 6 values");
  if (query.data() != current.data()) std::memmove(query.data(), current.data(), current.size() * sizeof(float));
  const Quat inverse = quat_conjugate(root_rotation);
  for (std::size_t k = 0; k < kTrajectoryPoints; ++k) {
    const Vec3 p = quat_rotate(inverse, sub(trajectory.positions[k], root_position));
    const Vec3 d = quat_rotate(inverse, quat_rotate(trajectory.rotations[k], kForward));
    query[pos->offset + 2 * k] = p.x;
    query[pos->offset + 2 * k + 1] = p.z;
    query[dir->offset + 2 * k] = d.x;
    query[dir->offset + 2 * k + 1] = d.z;
  }
  return Status::success();
}

SpringDecay::SpringDecay(float halflife, float dt) noexcept
    : y_(half_damping(halflife)), e_(std::exp(-half_damping(halflife) * dt)), dt_(dt) {}

void SpringDecay::operator()(Vec3& x, Vec3& v) const noexcept {
  const Vec3 j1 = add(v, scale(x, y_));
  x = scale(add(x, scale(j1, dt_)), e_);
  v = scale(sub(v, scale(j1, y_ * dt_)), e_);
}

void spring_decay(Vec3& x, Vec3& v, float halflife, float dt) noexcept { SpringDecay(halflife, dt)(x, v); }

}  // namespace lmm
