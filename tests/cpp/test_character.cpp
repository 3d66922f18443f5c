// Characters: basic mode plays the database frame by frame between searches and never runs off a
// clip; learned mode runs projector, decompressor and stepper; batched ticks equal single ones;
// ticks are deterministic and never allocate; misuse gives clear errors.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "lmm/lmm.h"
#include "test_util.h"

extern std::size_t lmm_test_allocations() noexcept;

namespace lmm {
namespace {

constexpr int kStepperRole = 2, kProjectorRole = 3;
constexpr float kDt = 1.0f / 60;

// A raw database (x and y) of two clips of random frames.
tools::ModelSpec raw_spec(unsigned seed, std::uint32_t frames = 240) {
  tools::ModelSpec s = test::small_spec(seed, 5, 3, {8}, frames);
  std::mt19937 rng(seed + 7);
  s.networks.clear();
  s.db_z.reset();
  s.z_size = 0;
  s.clips = {{"a", 0, frames / 2}, {"b", frames / 2, frames}};
  tools::TensorSpec y;
  y.rows = frames;
  y.cols = s.y_size;
  y.f32 = test::random_floats(rng, std::size_t(frames) * s.y_size, -0.5f, 0.5f);
  s.db_y = y;
  return s;
}

// Decompressor, stepper and projector (small random networks), and a database x, z.
tools::ModelSpec learned_spec(unsigned seed) {
  tools::ModelSpec s = test::small_spec(seed, 5, 4, {16}, 16);
  std::mt19937 rng(seed + 1000);
  const std::uint32_t xs = s.x_size, z = s.z_size;
  s.networks.push_back(test::random_network(rng, kStepperRole, {xs + z, 32, xs + z}));
  // Small deltas: a random stepper would otherwise run away within the test's frames.
  for (float& v : s.networks.back().output_std) v *= 0.01f;
  for (float& v : s.networks.back().output_mean) v *= 0.01f;
  s.networks.push_back(test::random_network(rng, kProjectorRole, {xs, 32, xs + z}));
  return s;
}

PadInput pad_for(int frame, int who = 0) {
  PadInput p;
  const float a = 0.02f * float(frame) + float(who);
  p.stick_x = std::sin(a);
  p.stick_y = std::cos(a);
  p.run = (frame / 90 + who) % 2 == 1;
  return p;
}

struct Basic {
  Model model;
  SearchIndex index;
};

Basic basic_model(unsigned seed, KernelPath path = KernelPath::Auto) {
  LoadOptions o;
  o.kernel_path = path;
  auto m = test::load_spec(raw_spec(seed), o);
  EXPECT_TRUE(m.ok()) << m.status().message();
  auto index = SearchIndex::build(*m);
  EXPECT_TRUE(index.ok()) << index.status().message();
  return Basic{std::move(m).value(), std::move(index).value()};
}

TEST(Character, BasicPlaysTheDatabaseFrameByFrameBetweenSearches) {
  Basic b = basic_model(11);
  CharacterSettings s;
  s.search_interval = 10;
  s.force_search_velocity = s.force_search_facing = 1e9f;  // the timer only
  auto c = Character::create(b.model, &b.index, s);
  ASSERT_TRUE(c.ok()) << c.status().message();
  TickScratch scratch(b.model, 1);
  std::int64_t last = -1;
  const std::uint32_t half = b.model.database().frames / 2;
  for (int f = 0; f < 200; ++f) {
    ASSERT_TRUE(c->tick(pad_for(f), kDt, scratch).ok());
    const TickStats& st = c->stats();
    EXPECT_EQ(st.searched, f % 10 == 0) << "frame " << f;
    if (!st.transitioned && f > 0) {
      EXPECT_EQ(st.frame, last + 1) << "between searches the next frame plays";
    }
    if (st.searched && f > 0) {
      EXPECT_GE(st.cost, 0.0f);
    }
    // Searches never land within ignore_clip_end of a clip's end, so playback never leaves a clip.
    const std::uint32_t end = st.frame < half ? half : b.model.database().frames;
    EXPECT_LT(st.frame, end);
    last = st.frame;
    for (const Vec3& p : c->pose().global_positions) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.z));
  }
}

TEST(Character, BasicMovesOnAtTheEndOfAClip) {
  Basic b = basic_model(12);
  CharacterSettings s;
  s.search_interval = 100000;  // never by the timer
  s.force_search_velocity = s.force_search_facing = 1e9f;
  auto c = Character::create(b.model, &b.index, s);
  ASSERT_TRUE(c.ok());
  TickScratch scratch(b.model, 1);
  int searches = 0;
  for (int f = 0; f < 400; ++f) {
    ASSERT_TRUE(c->tick(PadInput{}, kDt, scratch).ok());
    searches += c->stats().searched;
    const std::int64_t frame = c->stats().frame;
    ASSERT_TRUE(frame >= 0 && frame < std::int64_t(b.model.database().frames));
    if (f > 0 && c->stats().searched) {
      EXPECT_TRUE(c->stats().transitioned) << "a clip's end forces a move";
    }
  }
  EXPECT_GE(searches, 3) << "400 frames of clips of 120 need a search at each clip end";
}

TEST(Character, TheShownPoseSettlesOnTheDatabaseFrame) {
  Basic b = basic_model(13);
  CharacterSettings s;
  s.search_interval = 100000;
  s.force_search_velocity = s.force_search_facing = 1e9f;
  auto c = Character::create(b.model, &b.index, s);
  ASSERT_TRUE(c.ok());
  TickScratch scratch(b.model, 1);
  for (int f = 0; f < 60; ++f) ASSERT_TRUE(c->tick(PadInput{}, kDt, scratch).ok());
  // One search at the start, then 59 frames of playback: the offsets of the first pose are zero.
  std::vector<float> y(b.model.pose_size());
  ASSERT_TRUE(lookup_raw_frame(b.model, std::uint32_t(c->stats().frame), y).ok());
  Pose want(b.model.skeleton());
  ASSERT_TRUE(decode_local_pose(b.model, y, want).ok());
  for (std::size_t j = 1; j < want.joint_count(); ++j) {
    EXPECT_NEAR(c->pose().local_positions[j].x, want.local_positions[j].x, 1e-5f);
    EXPECT_NEAR(c->pose().local_rotations[j].w, want.local_rotations[j].w, 1e-5f);
  }
}

TEST(Character, LearnedRunsTheThreeNetworks) {
  auto m = test::load_spec(learned_spec(21));
  ASSERT_TRUE(m.ok()) << m.status().message();
  CharacterSettings s;
  s.mode = CharacterMode::Learned;
  auto c = Character::create(*m, nullptr, s);
  ASSERT_TRUE(c.ok()) << c.status().message();
  TickScratch scratch(*m, 1);
  ASSERT_TRUE(c->tick(pad_for(0), kDt, scratch).ok());
  EXPECT_TRUE(c->stats().searched && c->stats().transitioned) << "the first tick takes the projection";
  // After the tick the stepper has moved (x, z) on from the projection.
  std::vector<float> before(c->features().begin(), c->features().end());
  ASSERT_TRUE(c->tick(pad_for(1), kDt, scratch).ok());
  bool moved = false;
  for (std::size_t i = 0; i < before.size(); ++i) moved |= before[i] != c->features()[i];
  EXPECT_TRUE(moved) << "the stepper advances x each tick";
  for (int f = 2; f < 120; ++f) ASSERT_TRUE(c->tick(pad_for(f), kDt, scratch).ok());
  for (const Vec3& p : c->pose().global_positions) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
}

TEST(Character, BatchedTicksEqualSingleTicksAndAreDeterministic) {
  auto m = test::load_spec(learned_spec(31));
  ASSERT_TRUE(m.ok());
  CharacterSettings s;
  s.mode = CharacterMode::Learned;
  constexpr int kCharacters = 5;
  std::vector<Character> batched, single;
  for (int i = 0; i < kCharacters; ++i) {
    batched.push_back(std::move(Character::create(*m, nullptr, s, Vec3{float(i), 0, 0}, 0.3f * float(i))).value());
    single.push_back(std::move(Character::create(*m, nullptr, s, Vec3{float(i), 0, 0}, 0.3f * float(i))).value());
  }
  TickScratch many(*m, kCharacters), one(*m, 1);
  std::vector<Character*> ptrs;
  ptrs.reserve(batched.size());
  for (Character& c : batched) ptrs.push_back(&c);
  std::vector<PadInput> pads(kCharacters);
  for (int f = 0; f < 90; ++f) {
    for (int i = 0; i < kCharacters; ++i) pads[std::size_t(i)] = pad_for(f, i);
    ASSERT_TRUE(tick_characters(ptrs, pads, kDt, many).ok());
    for (int i = 0; i < kCharacters; ++i) ASSERT_TRUE(single[std::size_t(i)].tick(pads[std::size_t(i)], kDt, one).ok());
  }
  for (int i = 0; i < kCharacters; ++i) {
    const Pose& a = batched[std::size_t(i)].pose();
    const Pose& b = single[std::size_t(i)].pose();
    for (std::size_t j = 0; j < a.joint_count(); ++j) {
      // Batch and single-row kernels sum in other orders: close, not equal.
      EXPECT_NEAR(a.global_positions[j].x, b.global_positions[j].x, 1e-3f) << "character " << i << " joint " << j;
      EXPECT_NEAR(a.global_positions[j].z, b.global_positions[j].z, 1e-3f);
    }
  }
  // The same character on the same pads twice: the same pose, bit for bit.
  Basic b = basic_model(32);
  CharacterSettings bs;
  auto c1 = Character::create(b.model, &b.index, bs), c2 = Character::create(b.model, &b.index, bs);
  TickScratch scratch(b.model, 1);
  for (int f = 0; f < 150; ++f) {
    ASSERT_TRUE(c1->tick(pad_for(f), kDt, scratch).ok());
    ASSERT_TRUE(c2->tick(pad_for(f), kDt, scratch).ok());
  }
  for (std::size_t j = 0; j < c1->pose().joint_count(); ++j)
    ASSERT_EQ(c1->pose().global_positions[j].x, c2->pose().global_positions[j].x);
}

TEST(Character, NoAllocationPerTick) {
  Basic b = basic_model(41);
  auto m = test::load_spec(learned_spec(42));
  ASSERT_TRUE(m.ok());
  CharacterSettings learned;
  learned.mode = CharacterMode::Learned;
  auto basic_c = Character::create(b.model, &b.index, CharacterSettings{});
  auto learned_c = Character::create(*m, nullptr, learned);
  ASSERT_TRUE(basic_c.ok() && learned_c.ok());
  TickScratch bs(b.model, 1), ls(*m, 1);
  ASSERT_TRUE(basic_c->tick(pad_for(0), kDt, bs).ok());
  ASSERT_TRUE(learned_c->tick(pad_for(0), kDt, ls).ok());
  std::size_t before = lmm_test_allocations();
  for (int f = 1; f < 100; ++f) ASSERT_TRUE(basic_c->tick(pad_for(f), kDt, bs).ok());
  EXPECT_EQ(lmm_test_allocations(), before) << "a basic tick allocated";
  before = lmm_test_allocations();
  for (int f = 1; f < 100; ++f) ASSERT_TRUE(learned_c->tick(pad_for(f), kDt, ls).ok());
  EXPECT_EQ(lmm_test_allocations(), before) << "a learned tick allocated";
}

TEST(Character, BadUse) {
  Basic b = basic_model(51);
  auto m = test::load_spec(learned_spec(52));
  ASSERT_TRUE(m.ok());
  auto no_index = Character::create(b.model, nullptr, CharacterSettings{});
  EXPECT_EQ(no_index.status().code(), ErrorCode::InvalidArgument);
  CharacterSettings learned;
  learned.mode = CharacterMode::Learned;
  auto no_networks = Character::create(b.model, nullptr, learned);
  EXPECT_EQ(no_networks.status().code(), ErrorCode::MissingData);
  EXPECT_NE(no_networks.status().message().find("decompressor"), std::string::npos) << no_networks.status().message();
  auto no_y = Character::create(*m, &b.index, CharacterSettings{});
  EXPECT_EQ(no_y.status().code(), ErrorCode::MissingData);
  CharacterSettings bad;
  bad.inertialization_halflife = 0.0f;
  EXPECT_EQ(Character::create(b.model, &b.index, bad).status().code(), ErrorCode::InvalidArgument);

  auto basic_c = Character::create(b.model, &b.index, CharacterSettings{});
  auto learned_c = Character::create(*m, nullptr, learned);
  ASSERT_TRUE(basic_c.ok() && learned_c.ok());
  TickScratch other(*m, 1);
  EXPECT_EQ(basic_c->tick(PadInput{}, kDt, other).code(), ErrorCode::InvalidArgument) << "scratch of another model";
  TickScratch mine(b.model, 1);
  EXPECT_EQ(basic_c->tick(PadInput{}, 0.0f, mine).code(), ErrorCode::InvalidArgument) << "dt of zero";
  std::vector<Character*> mixed{&*basic_c, &*learned_c};
  std::vector<PadInput> pads(2);
  TickScratch two(b.model, 2);
  EXPECT_EQ(tick_characters(mixed, pads, kDt, two).code(), ErrorCode::InvalidArgument) << "two models";
  std::vector<Character*> both{&*basic_c, &*basic_c};
  EXPECT_EQ(tick_characters(both, Span<const PadInput>(pads.data(), 1), kDt, two).code(), ErrorCode::InvalidArgument)
      << "one pad for two";
  EXPECT_EQ(tick_characters(both, pads, kDt, mine).code(), ErrorCode::InvalidArgument) << "scratch for one";
}

// An engine ticks its characters on worker threads: one model and one search index shared, a
// character and a scratch per thread. Every thread's poses equal one thread's, bit for bit (run
// under ./run test --sanitize=thread, which also checks that nothing shared is written).
TEST(Character, ThreadsSharingOneModelAndIndexAgreeWithOneThread) {
  auto learned = test::load_spec(learned_spec(41));
  ASSERT_TRUE(learned.ok()) << learned.status().message();
  Basic basic = basic_model(42);
  constexpr int kThreads = 4, kTicks = 40;
  auto play = [&](int who, std::vector<Vec3>* out) {
    const bool is_learned = who % 2 == 0;
    const Model& model = is_learned ? *learned : basic.model;
    CharacterSettings s;
    s.mode = is_learned ? CharacterMode::Learned : CharacterMode::Basic;
    auto c = Character::create(model, is_learned ? nullptr : &basic.index, s);
    TickScratch scratch(model, 1);
    if (!c) return false;
    for (int f = 0; f < kTicks; ++f)
      if (!c->tick(pad_for(f, who), kDt, scratch)) return false;
    out->assign(c->pose().global_positions.begin(), c->pose().global_positions.end());
    return true;
  };
  std::vector<std::vector<Vec3>> alone(kThreads), together(kThreads);
  for (int t = 0; t < kThreads; ++t) ASSERT_TRUE(play(t, &alone[std::size_t(t)]));
  std::vector<char> ok(kThreads, 0);
  std::vector<std::thread> threads;
  threads.reserve(kThreads);
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] { ok[std::size_t(t)] = play(t, &together[std::size_t(t)]); });
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_TRUE(ok[std::size_t(t)]) << "thread " << t;
    ASSERT_EQ(alone[std::size_t(t)].size(), together[std::size_t(t)].size());
    for (std::size_t j = 0; j < alone[std::size_t(t)].size(); ++j) {
      const Vec3 &a = alone[std::size_t(t)][j], &b = together[std::size_t(t)][j];
      EXPECT_TRUE(a.x == b.x && a.y == b.y && a.z == b.z) << "thread " << t << " joint " << j;
    }
  }
}

}  // namespace
}  // namespace lmm
