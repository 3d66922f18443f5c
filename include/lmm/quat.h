// Vectors, quaternions and the rotation arithmetic of poses, heap-free: the full runtime's pose
// decoding (lmm/pose.h) and the micro runtime's (lmm/micro.h) share them. Quaternions are
// (w, x, y, z), Hamilton product, rotating column vectors; metres.
#pragma once

#include "lmm/export.h"

namespace lmm {

struct Vec3 {
  float x = 0, y = 0, z = 0;
};

struct Quat {
  float w = 1, x = 0, y = 0, z = 0;
};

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

// A joint's global transform from its parent's global one and its own local one (forward
// kinematics, one joint): rotation = parent * local, position = parent + parent-rotated local.
LMM_API void compose_transform(const Quat& parent_rotation, const Vec3& parent_position, const Quat& local_rotation,
                               const Vec3& local_position, Quat* rotation, Vec3* position) noexcept;

}  // namespace lmm
