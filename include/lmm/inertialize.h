// Inertialization: at a transition the animation jumps from one pose to another; instead of
// cross-fading two animations, the difference between the old pose and the new one (per joint
// rotation and position, their velocities, and the root's velocities) becomes an offset added
// to the new animation, which decays to zero with a critically damped spring of a given
// half-life. Only the animation playing now is evaluated (Bollo 2016; the reference
// implementation's controller.cpp). Sized once per skeleton; nothing allocates afterwards.
#pragma once

#include <cstddef>
#include <vector>
#include "lmm/export.h"

#include "lmm/pose.h"
#include "lmm/status.h"

namespace lmm {

class LMM_API Inertializer {
 public:
  Inertializer() = default;
  explicit Inertializer(std::size_t joints);

  // A transition: from now on `dst` (the new animation's pose this frame) is shown offset so
  // that it continues `src` (the pose that would have played, before its offset). Joints 1.. of
  // the local rotations, positions and their velocities, and the root's velocities, are read.
  // InvalidArgument when the poses have another joint count than this inertializer.
  Status transition(const Pose& src, const Pose& dst);

  // The offsets decay by `dt` seconds with half-life `halflife`, then out = in + offsets (the
  // local transforms, velocities and root velocities of joints 1..; joint 0 is copied as it is).
  // `out` may be `in`. Global transforms are not touched: run forward_kinematics after.
  Status update(const Pose& in, float halflife, float dt, Pose& out);

  // Zero offsets (a character placed anew).
  void reset() noexcept;

  // The largest offset now: rotation (radians) and position (metres), over the joints.
  float max_rotation_offset() const noexcept;
  float max_position_offset() const noexcept;

  std::size_t joint_count() const noexcept { return rotation_.size(); }

 private:
  // Per joint: rotation offsets as rotation vectors, angular velocity offsets, position and
  // velocity offsets. Entry 0 is unused for rotations and positions; the root's velocities
  // have their own.
  std::vector<Vec3> rotation_, angular_velocity_, position_, velocity_;
  Vec3 root_velocity_, root_velocity_rate_, root_angular_velocity_, root_angular_velocity_rate_;
};

}  // namespace lmm
