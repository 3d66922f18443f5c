// From a pose vector y to what an engine uses: per-joint local rotations and positions, and
// global (character-space) transforms by forward kinematics. Same conventions as the trainer:
// quaternions are (w, x, y, z), Hamilton product, rotating column vectors; joint 0 is the
// simulation (root) bone at the character's origin; metres.
#pragma once

#include <cstddef>
#include <vector>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/quat.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm {

// Sized once for a skeleton; decode_pose fills it without allocating.
struct LMM_API Pose {
  Pose() = default;
  explicit Pose(std::size_t joints);
  explicit Pose(const Skeleton& skeleton) : Pose(skeleton.joint_count()) {}

  std::vector<Quat> local_rotations, global_rotations;
  std::vector<Vec3> local_positions, global_positions;
  std::vector<Vec3> local_velocities, local_angular_velocities;  // zero where y has none
  Vec3 root_velocity, root_angular_velocity;                     // in the root's frame
  float contacts[2] = {0, 0};                                    // left, right foot
  std::size_t joint_count() const noexcept { return local_rotations.size(); }
};

// Decodes y (pose_size values laid out as the model's y layout says) into `pose`: local
// transforms, then global ones by forward kinematics. A y with a NaN or infinite value is
// refused with InvalidArgument and `pose` is left as it was.
LMM_API Status decode_pose(const Model& model, Span<const float> y, Pose& pose);
// Only the local transforms and velocities (what an animation system blends); the global
// fields of `pose` are left as they were.
LMM_API Status decode_local_pose(const Model& model, Span<const float> y, Pose& pose);

// Global transforms from the local ones; parents[j] < j.
LMM_API void forward_kinematics(Span<const int> parents, Pose& pose) noexcept;

}  // namespace lmm
