// The controller of motion matching: a pad's stick -> the desired velocity and facing -> a
// simulated root driven toward them by critically damped springs -> the trajectory it predicts
// 20, 40 and 60 frames ahead -> the query x^ the search or the Projector takes. The springs are
// those of the reference implementation's controller.cpp (D. Holden, "Spring-It-On"), solved in
// closed form, so a prediction any time ahead costs the same as one step. World space is y up;
// the stick's y is the world's +z (the camera looks along +z), its x the world's +x.
#pragma once

#include <cstddef>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/pose.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm {

// One frame of a pad.
struct PadInput {
  float stick_x = 0.0f, stick_y = 0.0f;  // the movement stick, each in [-1, 1] (longer is clamped to 1)
  bool run = false;                      // held: run speeds instead of walk speeds
  // Strafe: face (face_x, face_y) (world x, z) whatever the movement; otherwise the character
  // faces where it moves and keeps its facing when the stick is still.
  bool strafe = false;
  float face_x = 0.0f, face_y = 1.0f;
};

struct ControllerSettings {
  // Speeds (m/s) by the direction of the stick relative to the facing: forward, sideways, back.
  float walk_forward = 1.75f, walk_side = 1.5f, walk_back = 1.25f;
  float run_forward = 4.0f, run_side = 3.0f, run_back = 2.5f;
  // Half-lives (s) of the springs toward the desired velocity and facing: a spring released at
  // rest covers half the way to its goal in one half-life.
  // 0.33 s is the reference's stiffness (its 0.27 s under its 4 ln 2 / halflife convention).
  float velocity_halflife = 0.33f;
  float rotation_halflife = 0.33f;
  // Sticks shorter than this are still (m/s of desired speed below this give no new facing).
  float dead_zone = 0.1f;
};

// The simulated root: world position, velocity and acceleration, facing (a rotation about y)
// and its angular velocity (world).
struct SimulationState {
  Vec3 position, velocity, acceleration;
  Quat rotation;
  Vec3 angular_velocity;
};

// What the pad asks for: a world velocity and a facing.
struct Desire {
  Vec3 velocity;
  Quat rotation;
};

// The trajectory's points in the order of the feature layout (20, 40, 60 frames ahead at 60 Hz).
constexpr std::size_t kTrajectoryPoints = 3;
constexpr int kTrajectoryFrames[kTrajectoryPoints] = {20, 40, 60};
constexpr float kTrajectoryRate = 60.0f;  // the rate kTrajectoryFrames count in

struct Trajectory {
  Vec3 positions[kTrajectoryPoints];
  Quat rotations[kTrajectoryPoints];
};

// The velocity and facing `pad` asks for, given the simulated root's state now (its facing
// scales the speeds and is kept when the stick is still).
LMM_API Desire desired(const PadInput& pad, const SimulationState& now, const ControllerSettings& settings) noexcept;

// Moves the simulated root on by `dt` seconds toward `desire`.
LMM_API void simulate(SimulationState& state, const Desire& desire, const ControllerSettings& settings,
                      float dt) noexcept;

// Where the simulated root will be kTrajectoryFrames ahead if the desire stays as it is.
LMM_API Trajectory predict(const SimulationState& state, const Desire& desire,
                           const ControllerSettings& settings) noexcept;

// The query x^: `current` (the features of the frame playing now, feature_size values) with its
// trajectory_position and trajectory_direction segments replaced by `trajectory` as seen from
// the character's root (root_position, root_rotation: the character's world transform).
// InvalidArgument for spans of the wrong size or a model whose x layout lacks those segments.
LMM_API Status build_query(const Model& model, Span<const float> current, const Trajectory& trajectory,
                           const Vec3& root_position, const Quat& root_rotation, Span<float> query);

// A critically damped spring of half-life `halflife` (s) moving x (velocity v) toward zero for
// `dt` seconds, exactly: how an inertialization offset decays. SpringDecay computes the
// exponential once for any number of values.
class LMM_API SpringDecay {
 public:
  SpringDecay(float halflife, float dt) noexcept;
  void operator()(Vec3& x, Vec3& v) const noexcept;

 private:
  float y_ = 0.0f, e_ = 1.0f, dt_ = 0.0f;
};
LMM_API void spring_decay(Vec3& x, Vec3& v, float halflife, float dt) noexcept;

// The facing of a rotation: the angle (radians, about +y, 0 = facing +z) of its forward axis.
LMM_API float heading(const Quat& rotation) noexcept;

}  // namespace lmm
