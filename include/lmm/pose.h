// From a pose vector y to what an engine uses: per-joint local rotations and positions, and
// global (character-space) transforms by forward kinematics. Same conventions as the trainer:
// quaternions are (w, x, y, z), Hamilton product, rotating column vectors; joint 0 is the
// simulation (root) bone at the character's origin; metres.
#pragma once

#include <cstddef>
#include <vector>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm {

struct Vec3 {
  float x = 0, y = 0, z = 0;
};

struct Quat {
  float w = 1, x = 0, y = 0, z = 0;
};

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

// The rotation whose matrix has the given first two columns (row-major 3x2: m00 m01 m10 m11 m20
// m21), re-orthonormalised by Gram-Schmidt.
LMM_API Quat quat_from_xform_xy(const float* m) noexcept;
LMM_API Quat quat_mul(const Quat& a, const Quat& b) noexcept;
LMM_API Vec3 quat_rotate(const Quat& q, const Vec3& v) noexcept;
// The inverse rotation of a unit quaternion.
LMM_API Quat quat_conjugate(const Quat& q) noexcept;
// q / |q| (the identity for a zero quaternion).
LMM_API Quat quat_normalised(const Quat& q) noexcept;
// q or -q, whichever has w >= 0: the same rotation, the shorter way round.
LMM_API Quat quat_abs(const Quat& q) noexcept;
// The rotation by |v| radians about v / |v| (a rotation vector, "scaled angle-axis"), and back
// (quat_to_rotation_vector gives the shorter way round).
LMM_API Quat quat_from_rotation_vector(const Vec3& v) noexcept;
LMM_API Vec3 quat_to_rotation_vector(const Quat& q) noexcept;

// Moves a root (position, rotation: character space to world) on by one step of `dt` seconds at
// `velocity` and `angular_velocity`, both given in the root's own frame (as the pose vector's
// root_velocity and root_angular_velocity are).
LMM_API void integrate_root(Vec3& position, Quat& rotation, const Vec3& velocity, const Vec3& angular_velocity,
                            float dt) noexcept;

}  // namespace lmm
