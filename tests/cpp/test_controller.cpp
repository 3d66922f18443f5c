// The controller and inertialization: a constant stick gives a straight trajectory of the
// stick's speed; the springs' closed form composes (two half steps are one step); strafing keeps
// the facing; the query holds the trajectory in the root's frame; an inertialization offset
// halves in one half-life, decays to zero, and the shown pose is continuous across a transition.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "lmm/lmm.h"
#include "test_util.h"

namespace lmm {
namespace {

// Not M_PI: POSIX's, which strict C++17 on MinGW (and MSVC without _USE_MATH_DEFINES) lacks.
constexpr float kPi = 3.14159265358979323846f;

float len(const Vec3& v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }

SimulationState settled(const PadInput& pad, const ControllerSettings& s, float seconds = 6.0f) {
  SimulationState state;
  for (int f = 0; f < int(seconds * 60); ++f) simulate(state, desired(pad, state, s), s, 1.0f / 60);
  return state;
}

TEST(Controller, ConstantStickGivesAStraightTrajectoryOfTheRightSpeed) {
  const ControllerSettings s;
  for (bool run : {false, true}) {
    PadInput pad;
    pad.stick_x = 0.6f;
    pad.stick_y = 0.8f;  // unit length, 36.87 degrees right of +z
    pad.run = run;
    const SimulationState state = settled(pad, s);
    const float speed = run ? s.run_forward : s.walk_forward;
    EXPECT_NEAR(len(state.velocity), speed, 1e-3f);
    EXPECT_NEAR(heading(state.rotation), std::atan2(0.6f, 0.8f), 1e-3f);
    const Trajectory t = predict(state, desired(pad, state, s), s);
    for (std::size_t k = 0; k < kTrajectoryPoints; ++k) {
      const float ahead = float(kTrajectoryFrames[k]) / kTrajectoryRate;
      EXPECT_NEAR(t.positions[k].x, state.position.x + 0.6f * speed * ahead, 2e-3f);
      EXPECT_NEAR(t.positions[k].z, state.position.z + 0.8f * speed * ahead, 2e-3f);
      EXPECT_NEAR(t.positions[k].y, 0.0f, 1e-6f);
      EXPECT_NEAR(heading(t.rotations[k]), std::atan2(0.6f, 0.8f), 1e-3f);
    }
  }
}

TEST(Controller, ClosedFormStepsCompose) {
  const ControllerSettings s;
  PadInput pad;
  pad.stick_x = -1.0f;
  pad.run = true;
  SimulationState a;
  a.velocity = Vec3{0.3f, 0.0f, 1.0f};
  a.angular_velocity = Vec3{0.0f, 2.0f, 0.0f};
  SimulationState b = a;
  const Desire d = desired(pad, a, s);
  simulate(a, d, s, 0.25f);
  simulate(b, d, s, 0.125f);
  simulate(b, d, s, 0.125f);
  EXPECT_NEAR(a.position.x, b.position.x, 1e-5f);
  EXPECT_NEAR(a.position.z, b.position.z, 1e-5f);
  EXPECT_NEAR(a.velocity.x, b.velocity.x, 1e-5f);
  EXPECT_NEAR(a.acceleration.x, b.acceleration.x, 1e-4f);
  EXPECT_NEAR(heading(a.rotation), heading(b.rotation), 1e-5f);
  EXPECT_NEAR(a.angular_velocity.y, b.angular_velocity.y, 1e-4f);
}

TEST(Controller, StrafeKeepsTheFacingAndStillKeepsIt) {
  const ControllerSettings s;
  PadInput pad;
  pad.stick_x = 1.0f;
  pad.strafe = true;
  pad.face_x = 0.0f;
  pad.face_y = 1.0f;
  SimulationState state = settled(pad, s);
  EXPECT_NEAR(state.velocity.x, s.walk_side, 1e-3f);
  EXPECT_NEAR(heading(state.rotation), 0.0f, 1e-4f);
  // Walk toward -x, then let go: the facing stays where it was.
  PadInput left;
  left.stick_x = -1.0f;
  state = settled(left, s, 4.0f);
  EXPECT_NEAR(std::fabs(heading(state.rotation)), kPi / 2, 1e-3f);
  const PadInput still;
  const Desire d = desired(still, state, s);
  EXPECT_EQ(len(d.velocity), 0.0f);
  EXPECT_NEAR(heading(d.rotation), heading(state.rotation), 1e-6f);
  // Non-finite sticks are still.
  PadInput bad;
  bad.stick_x = NAN;
  EXPECT_EQ(len(desired(bad, state, s).velocity), 0.0f);
}

TEST(Controller, QueryHoldsTheTrajectoryInTheRootsFrame) {
  auto m = test::load_spec(test::small_spec(3, 4, 3, {8}, 4));
  ASSERT_TRUE(m.ok()) << m.status().message();
  const std::size_t F = m->feature_size();
  std::vector<float> current(F), query(F);
  for (std::size_t i = 0; i < F; ++i) current[i] = float(i);
  Trajectory t;
  const Quat quarter{std::cos(kPi / 4), 0.0f, std::sin(kPi / 4), 0.0f};  // +z -> +x
  for (std::size_t k = 0; k < kTrajectoryPoints; ++k) {
    t.positions[k] = Vec3{1.0f + float(k + 1), 0.0f, 2.0f};  // along +x from the root at (1, 0, 2)
    t.rotations[k] = quarter;
  }
  ASSERT_TRUE(build_query(*m, current, t, Vec3{1.0f, 0.0f, 2.0f}, quarter, query).ok());
  const Segment* pos = m->x_layout().find("trajectory_position");
  const Segment* dir = m->x_layout().find("trajectory_direction");
  for (std::size_t k = 0; k < kTrajectoryPoints; ++k) {
    // The root faces +x, so points along +x are straight ahead: local (0, k + 1), facing (0, 1).
    EXPECT_NEAR(query[pos->offset + 2 * k], 0.0f, 1e-5f);
    EXPECT_NEAR(query[pos->offset + 2 * k + 1], float(k + 1), 1e-5f);
    EXPECT_NEAR(query[dir->offset + 2 * k], 0.0f, 1e-5f);
    EXPECT_NEAR(query[dir->offset + 2 * k + 1], 1.0f, 1e-5f);
  }
  for (std::size_t i = 0; i < pos->offset; ++i) EXPECT_EQ(query[i], current[i]) << "the pose features are kept";
  std::vector<float> small(F - 1);
  EXPECT_EQ(build_query(*m, small, t, Vec3{}, Quat{}, query).code(), ErrorCode::InvalidArgument);
}

TEST(Inertialization, AnOffsetHalvesInOneHalfLifeAndDecaysToZero) {
  constexpr float kHalfLife = 0.2f;
  Vec3 x{1.0f, -2.0f, 0.5f}, v{};
  spring_decay(x, v, kHalfLife, kHalfLife);
  EXPECT_NEAR(x.x, 0.5f, 1e-4f);
  EXPECT_NEAR(x.y, -1.0f, 2e-4f);
  float last = len(x);
  for (int f = 0; f < 600; ++f) {
    spring_decay(x, v, kHalfLife, 1.0f / 60);
    EXPECT_LE(len(x), last + 1e-7f) << "a critically damped offset released at rest never overshoots";
    last = len(x);
  }
  EXPECT_LT(last, 1e-6f);
}

Pose random_pose(std::mt19937& rng, std::size_t joints) {
  Pose p(joints);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (std::size_t j = 0; j < joints; ++j) {
    p.local_rotations[j] = quat_normalised(Quat{n(rng), n(rng), n(rng), n(rng)});
    p.local_positions[j] = Vec3{n(rng), n(rng), n(rng)};
    p.local_velocities[j] = Vec3{n(rng), n(rng), n(rng)};
    p.local_angular_velocities[j] = Vec3{n(rng), n(rng), n(rng)};
  }
  p.root_velocity = Vec3{n(rng), 0.0f, n(rng)};
  return p;
}

float rotation_gap(const Quat& a, const Quat& b) {
  return len(quat_to_rotation_vector(quat_mul(a, quat_conjugate(b))));
}

TEST(Inertialization, ThePoseIsContinuousAcrossATransitionAndSettlesOnTheNewOne) {
  std::mt19937 rng(5);
  constexpr std::size_t kJoints = 7;
  constexpr float kHalfLife = 0.1f, kDt = 1.0f / 60;
  Inertializer in(kJoints);
  const Pose a = random_pose(rng, kJoints), b = random_pose(rng, kJoints), c = random_pose(rng, kJoints);
  Pose shown(kJoints);
  ASSERT_TRUE(in.update(a, kHalfLife, kDt, shown).ok());
  for (std::size_t j = 1; j < kJoints; ++j)
    EXPECT_LT(rotation_gap(shown.local_rotations[j], a.local_rotations[j]), 1e-6f);
  // a -> b, then at once b -> c: what is shown continues what was shown (an instant later).
  ASSERT_TRUE(in.transition(a, b).ok());
  Pose first(kJoints);
  ASSERT_TRUE(in.update(b, kHalfLife, 1e-6f, first).ok());
  for (std::size_t j = 1; j < kJoints; ++j) {
    EXPECT_LT(rotation_gap(first.local_rotations[j], a.local_rotations[j]), 1e-4f) << "joint " << j;
    EXPECT_NEAR(first.local_positions[j].x, a.local_positions[j].x, 1e-4f);
    EXPECT_NEAR(first.local_velocities[j].z, a.local_velocities[j].z, 5e-3f);  // the offset moves fastest
  }
  EXPECT_NEAR(first.root_velocity.x, a.root_velocity.x, 1e-4f);
  ASSERT_TRUE(in.transition(b, c).ok());
  Pose second(kJoints);
  ASSERT_TRUE(in.update(c, kHalfLife, 1e-6f, second).ok());
  for (std::size_t j = 1; j < kJoints; ++j)
    EXPECT_LT(rotation_gap(second.local_rotations[j], first.local_rotations[j]), 1e-4f) << "joint " << j;
  // Then it settles on c.
  for (int f = 0; f < 300; ++f) ASSERT_TRUE(in.update(c, kHalfLife, kDt, shown).ok());
  for (std::size_t j = 1; j < kJoints; ++j) {
    EXPECT_LT(rotation_gap(shown.local_rotations[j], c.local_rotations[j]), 1e-4f);
    EXPECT_NEAR(shown.local_positions[j].y, c.local_positions[j].y, 1e-4f);
  }
  EXPECT_LT(in.max_rotation_offset(), 1e-4f);
  EXPECT_LT(in.max_position_offset(), 1e-4f);
  Pose wrong(kJoints + 1);
  EXPECT_EQ(in.transition(a, wrong).code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(in.update(wrong, kHalfLife, kDt, shown).code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace lmm
