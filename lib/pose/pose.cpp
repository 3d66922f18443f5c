// Pose decoding and forward kinematics. The conversions mirror train/lmm_train/quat.py, and the
// golden-vector tests pin the two together.
#include "lmm/pose.h"

#include <cmath>
#include <string>

#include "format/model_access.h"
#include "network.h"

namespace lmm {

Pose::Pose(std::size_t joints)
    : local_rotations(joints),
      global_rotations(joints),
      local_positions(joints),
      global_positions(joints),
      local_velocities(joints),
      local_angular_velocities(joints) {}

Quat quat_mul(const Quat& a, const Quat& b) noexcept {
  return Quat{a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Vec3 quat_rotate(const Quat& q, const Vec3& v) noexcept {
  // v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
  const Vec3 t{2.0f * (q.y * v.z - q.z * v.y), 2.0f * (q.z * v.x - q.x * v.z), 2.0f * (q.x * v.y - q.y * v.x)};
  return Vec3{v.x + q.w * t.x + (q.y * t.z - q.z * t.y), v.y + q.w * t.y + (q.z * t.x - q.x * t.z),
              v.z + q.w * t.z + (q.x * t.y - q.y * t.x)};
}

Quat quat_conjugate(const Quat& q) noexcept { return Quat{q.w, -q.x, -q.y, -q.z}; }

Quat quat_normalised(const Quat& q) noexcept {
  const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 0.0f)) return Quat{};
  return Quat{q.w / n, q.x / n, q.y / n, q.z / n};
}

Quat quat_abs(const Quat& q) noexcept { return q.w < 0.0f ? Quat{-q.w, -q.x, -q.y, -q.z} : q; }

Quat quat_from_rotation_vector(const Vec3& v) noexcept {
  // In double: small angles lose nothing to sin(a/2)/a's cancellation.
  const double angle = std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
  if (angle < 1e-9) return quat_normalised(Quat{1.0f, v.x * 0.5f, v.y * 0.5f, v.z * 0.5f});
  const double s = std::sin(angle * 0.5) / angle;
  return Quat{float(std::cos(angle * 0.5)), float(v.x * s), float(v.y * s), float(v.z * s)};
}

Vec3 quat_to_rotation_vector(const Quat& q) noexcept {
  const Quat a = quat_abs(q);
  const double s = std::sqrt(double(a.x) * a.x + double(a.y) * a.y + double(a.z) * a.z);
  if (s < 1e-9) return Vec3{2.0f * a.x, 2.0f * a.y, 2.0f * a.z};
  const double k = 2.0 * std::atan2(s, double(a.w)) / s;
  return Vec3{float(a.x * k), float(a.y * k), float(a.z * k)};
}

void integrate_root(Vec3& position, Quat& rotation, const Vec3& velocity, const Vec3& angular_velocity,
                    float dt) noexcept {
  const Vec3 v = quat_rotate(rotation, velocity);
  const Vec3 w = quat_rotate(rotation, angular_velocity);
  position = Vec3{position.x + v.x * dt, position.y + v.y * dt, position.z + v.z * dt};
  rotation = quat_normalised(quat_mul(quat_from_rotation_vector(Vec3{w.x * dt, w.y * dt, w.z * dt}), rotation));
}

namespace {

Vec3 cross(const Vec3& a, const Vec3& b) noexcept {
  return Vec3{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

Vec3 normalised(const Vec3& v) noexcept {
  const float n = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  if (!(n > 0.0f)) return Vec3{0, 0, 0};
  return Vec3{v.x / n, v.y / n, v.z / n};
}

// Rotation matrix (columns c0 c1 c2) to quaternion, branching on the largest diagonal term.
Quat quat_from_columns(const Vec3& c0, const Vec3& c1, const Vec3& c2) noexcept {
  const float m00 = c0.x, m10 = c0.y, m20 = c0.z;
  const float m01 = c1.x, m11 = c1.y, m21 = c1.z;
  const float m02 = c2.x, m12 = c2.y, m22 = c2.z;
  Quat q;
  if (m22 < 0.0f) {
    if (m00 > m11) {
      q = Quat{m21 - m12, 1.0f + m00 - m11 - m22, m10 + m01, m02 + m20};
    } else {
      q = Quat{m02 - m20, m10 + m01, 1.0f - m00 + m11 - m22, m21 + m12};
    }
  } else {
    if (m00 < -m11) {
      q = Quat{m10 - m01, m02 + m20, m21 + m12, 1.0f - m00 - m11 + m22};
    } else {
      q = Quat{1.0f + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01};
    }
  }
  return quat_normalised(q);
}

Vec3 load3(const float* p) noexcept { return Vec3{p[0], p[1], p[2]}; }

}  // namespace

Quat quat_from_xform_xy(const float* m) noexcept {
  const Vec3 x{m[0], m[2], m[4]};
  const Vec3 y{m[1], m[3], m[5]};
  const Vec3 c2 = normalised(cross(x, y));
  const Vec3 c1 = normalised(cross(c2, x));
  const Vec3 c0 = normalised(x);
  return quat_from_columns(c0, c1, c2);
}

void forward_kinematics(Span<const int> parents, Pose& pose) noexcept {
  const std::size_t joints = parents.size() < pose.joint_count() ? parents.size() : pose.joint_count();
  for (std::size_t j = 0; j < joints; ++j) {
    const int p = parents[j];
    if (p < 0) {
      pose.global_rotations[j] = pose.local_rotations[j];
      pose.global_positions[j] = pose.local_positions[j];
      continue;
    }
    const Quat& gr = pose.global_rotations[static_cast<std::size_t>(p)];
    const Vec3& gp = pose.global_positions[static_cast<std::size_t>(p)];
    const Vec3 offset = quat_rotate(gr, pose.local_positions[j]);
    pose.global_positions[j] = Vec3{gp.x + offset.x, gp.y + offset.y, gp.z + offset.z};
    pose.global_rotations[j] = quat_mul(gr, pose.local_rotations[j]);
  }
}

Status decode_local_pose(const Model& model, Span<const float> y, Pose& pose) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "decode_pose"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(model);
  const detail::PoseLayout& L = m.pose_layout;
  if (!L.problem.empty()) return Status(ErrorCode::MissingData, m.name + ": cannot decode poses: " + L.problem);
  const std::size_t joints = m.skeleton.joint_count();
  if (y.size() != m.y_layout.size)
    return Status(ErrorCode::InvalidArgument,
                  "y has " + std::to_string(y.size()) + " values, expected " + std::to_string(m.y_layout.size));
  if (pose.joint_count() != joints)
    return Status(ErrorCode::InvalidArgument, "the pose has " + std::to_string(pose.joint_count()) +
                                                  " joints, the skeleton " + std::to_string(joints));
  if (Status st = detail::check_finite(y, "y"); !st) return st;
  const float* v = y.data();
  pose.local_rotations[0] = Quat{};
  pose.local_positions[0] = Vec3{};
  pose.local_velocities[0] = Vec3{};
  pose.local_angular_velocities[0] = Vec3{};
  for (std::size_t j = 1; j < joints; ++j) {
    const std::size_t s = j - 1;
    pose.local_positions[j] = load3(v + L.local_position + 3 * s);
    pose.local_rotations[j] = quat_from_xform_xy(v + L.local_rotation_xform_xy + 6 * s);
    pose.local_velocities[j] = L.local_velocity >= 0 ? load3(v + L.local_velocity + 3 * s) : Vec3{};
    pose.local_angular_velocities[j] =
        L.local_angular_velocity >= 0 ? load3(v + L.local_angular_velocity + 3 * s) : Vec3{};
  }
  pose.root_velocity = L.root_velocity >= 0 ? load3(v + L.root_velocity) : Vec3{};
  pose.root_angular_velocity = L.root_angular_velocity >= 0 ? load3(v + L.root_angular_velocity) : Vec3{};
  pose.contacts[0] = L.contacts >= 0 ? v[L.contacts] : 0.0f;
  pose.contacts[1] = L.contacts >= 0 ? v[L.contacts + 1] : 0.0f;
  return Status::success();
}

Status decode_pose(const Model& model, Span<const float> y, Pose& pose) {
  Status st = decode_local_pose(model, y, pose);
  if (!st) return st;
  const Skeleton& s = model.skeleton();
  forward_kinematics(Span<const int>(s.parents.data(), s.parents.size()), pose);
  return Status::success();
}

}  // namespace lmm
