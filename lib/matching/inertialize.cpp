// Offsets that carry the old pose into the new one and decay with a critically damped spring.
// See include/lmm/inertialize.h.
#include "lmm/inertialize.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "lmm/controller.h"
#include "matching/vec3.h"

namespace lmm {
namespace {

using detail::add;
using detail::length;
using detail::sub;

// Offsets below these (with their rates) are zero: a millionth of a radian or a tenth of a
// micrometre is nothing to see, and exact zeros let update() skip the settled joints.
constexpr float kSettledRadians = 1e-6f, kSettledMetres = 1e-7f;

void settle(Vec3& x, Vec3& v, float below) noexcept {
  if (std::fabs(x.x) < below && std::fabs(x.y) < below && std::fabs(x.z) < below && std::fabs(v.x) < below &&
      std::fabs(v.y) < below && std::fabs(v.z) < below)
    x = v = Vec3{};
}

Status check(const Pose& p, std::size_t joints, const char* what) {
  if (p.joint_count() != joints || p.local_positions.size() != joints || p.local_velocities.size() != joints ||
      p.local_angular_velocities.size() != joints)
    return Status(ErrorCode::InvalidArgument, std::string("inertialize: ") + what + " has " +
                                                  std::to_string(p.joint_count()) + " joints, not " +
                                                  std::to_string(joints));
  return Status::success();
}

}  // namespace

Inertializer::Inertializer(std::size_t joints)
    : rotation_(joints), angular_velocity_(joints), position_(joints), velocity_(joints) {}

void Inertializer::reset() noexcept {
  std::fill(rotation_.begin(), rotation_.end(), Vec3{});
  std::fill(angular_velocity_.begin(), angular_velocity_.end(), Vec3{});
  std::fill(position_.begin(), position_.end(), Vec3{});
  std::fill(velocity_.begin(), velocity_.end(), Vec3{});
  root_velocity_ = root_velocity_rate_ = root_angular_velocity_ = root_angular_velocity_rate_ = Vec3{};
}

Status Inertializer::transition(const Pose& src, const Pose& dst) {
  const std::size_t J = joint_count();
  Status st = check(src, J, "the source pose");
  if (st) st = check(dst, J, "the destination pose");
  if (!st) return st;
  for (std::size_t j = 1; j < J; ++j) {
    // What is shown now (source + its offset) minus what the new animation shows.
    const Quat shown = quat_mul(quat_from_rotation_vector(rotation_[j]), src.local_rotations[j]);
    rotation_[j] = quat_to_rotation_vector(quat_mul(shown, quat_conjugate(dst.local_rotations[j])));
    angular_velocity_[j] =
        sub(add(angular_velocity_[j], src.local_angular_velocities[j]), dst.local_angular_velocities[j]);
    position_[j] = sub(add(position_[j], src.local_positions[j]), dst.local_positions[j]);
    velocity_[j] = sub(add(velocity_[j], src.local_velocities[j]), dst.local_velocities[j]);
  }
  root_velocity_ = sub(add(root_velocity_, src.root_velocity), dst.root_velocity);
  root_angular_velocity_ = sub(add(root_angular_velocity_, src.root_angular_velocity), dst.root_angular_velocity);
  return Status::success();
}

Status Inertializer::update(const Pose& in, float halflife, float dt, Pose& out) {
  const std::size_t J = joint_count();
  Status st = check(in, J, "the input pose");
  if (st) st = check(out, J, "the output pose");
  if (!st) return st;
  out.local_rotations[0] = in.local_rotations[0];
  out.local_positions[0] = in.local_positions[0];
  out.local_velocities[0] = in.local_velocities[0];
  out.local_angular_velocities[0] = in.local_angular_velocities[0];
  const SpringDecay decay(halflife, dt);
  for (std::size_t j = 1; j < J; ++j) {
    decay(rotation_[j], angular_velocity_[j]);
    decay(position_[j], velocity_[j]);
    settle(rotation_[j], angular_velocity_[j], kSettledRadians);
    settle(position_[j], velocity_[j], kSettledMetres);
    // A settled joint (most of them, most of the time) costs no trigonometry.
    const bool still = rotation_[j].x == 0.0f && rotation_[j].y == 0.0f && rotation_[j].z == 0.0f;
    out.local_rotations[j] =
        still ? in.local_rotations[j] : quat_mul(quat_from_rotation_vector(rotation_[j]), in.local_rotations[j]);
    out.local_angular_velocities[j] = add(in.local_angular_velocities[j], angular_velocity_[j]);
    out.local_positions[j] = add(in.local_positions[j], position_[j]);
    out.local_velocities[j] = add(in.local_velocities[j], velocity_[j]);
  }
  decay(root_velocity_, root_velocity_rate_);
  decay(root_angular_velocity_, root_angular_velocity_rate_);
  out.root_velocity = add(in.root_velocity, root_velocity_);
  out.root_angular_velocity = add(in.root_angular_velocity, root_angular_velocity_);
  out.contacts[0] = in.contacts[0];
  out.contacts[1] = in.contacts[1];
  return Status::success();
}

float Inertializer::max_rotation_offset() const noexcept {
  float m = 0.0f;
  for (const Vec3& r : rotation_) m = std::max(m, length(r));
  return m;
}

float Inertializer::max_position_offset() const noexcept {
  float m = 0.0f;
  for (const Vec3& p : position_) m = std::max(m, length(p));
  return m;
}

}  // namespace lmm
