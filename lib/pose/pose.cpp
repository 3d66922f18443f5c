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

namespace {

Vec3 load3(const float* p) noexcept { return Vec3{p[0], p[1], p[2]}; }

}  // namespace

void forward_kinematics(Span<const int> parents, Pose& pose) noexcept {
  const std::size_t joints = parents.size() < pose.joint_count() ? parents.size() : pose.joint_count();
  for (std::size_t j = 0; j < joints; ++j) {
    const int p = parents[j];
    if (p < 0) {
      pose.global_rotations[j] = pose.local_rotations[j];
      pose.global_positions[j] = pose.local_positions[j];
      continue;
    }
    compose_transform(pose.global_rotations[static_cast<std::size_t>(p)],
                      pose.global_positions[static_cast<std::size_t>(p)], pose.local_rotations[j],
                      pose.local_positions[j], &pose.global_rotations[j], &pose.global_positions[j]);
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
