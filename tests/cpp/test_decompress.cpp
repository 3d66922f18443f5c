// The decompression API: misuse gives clear error codes, the hot calls never allocate, and one
// model shared by several threads gives the same results as one thread.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <thread>

#include "test_util.h"

// Counting allocator hook (alloc_hook.cpp): every operator new in this process counts.
std::size_t lmm_test_allocations() noexcept;

using namespace lmm;

TEST(Decompress, FrameMatchesExplicitXZ) {
  auto m = test::load_spec(test::small_spec(4, 6, 5, {32}, 9));
  ASSERT_TRUE(m.ok());
  Workspace ws(*m);
  std::vector<float> a(m->pose_size()), b(m->pose_size()), x(m->feature_size()), z(m->latent_size());
  for (std::uint32_t f = 0; f < 9; ++f) {
    ASSERT_TRUE(decompress_frame(*m, f, ws, a).ok());
    ASSERT_TRUE(database_features(*m, f, x).ok());
    ASSERT_TRUE(database_latent(*m, f, z).ok());
    ASSERT_TRUE(decompress(*m, x, z, ws, b).ok());
    EXPECT_EQ(a, b);
  }
}

TEST(Decompress, NoAllocationInTheHotCalls) {
  auto m = test::load_spec(test::small_spec(4, 23, 32, {512}, 40));
  ASSERT_TRUE(m.ok());
  constexpr std::size_t kRows = 8;
  Workspace ws(*m, kRows);
  std::vector<float> y(kRows * m->pose_size()), x(kRows * m->feature_size(), 0.5f), z(kRows * m->latent_size(), 0.1f);
  std::vector<std::uint32_t> frames{0, 3, 9, 1, 39, 2, 5, 7};
  Pose pose(m->skeleton());
  ASSERT_TRUE(decompress_frame(*m, 0, ws, Span<float>(y.data(), m->pose_size())).ok());  // warm up
  const std::size_t before = lmm_test_allocations();
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(decompress_frame(*m, 3, ws, Span<float>(y.data(), m->pose_size())).ok());
    ASSERT_TRUE(decompress_frames(*m, frames, ws, y).ok());
    ASSERT_TRUE(decompress_batch(*m, kRows, x, z, ws, y).ok());
    ASSERT_TRUE(decode_pose(*m, Span<const float>(y.data(), m->pose_size()), pose).ok());
  }
  EXPECT_EQ(lmm_test_allocations(), before) << "the decompression calls allocated";
  // And the counter does count. (A direct call: compilers may elide new-expressions.)
  void* p = ::operator new(16);
  EXPECT_GT(lmm_test_allocations(), before);
  ::operator delete(p);
}

TEST(Decompress, ThreadsSharingOneModelAgreeWithOneThread) {
  auto m = test::load_spec(test::small_spec(8, 23, 32, {512}, 200));
  ASSERT_TRUE(m.ok());
  const std::size_t ys = m->pose_size();
  std::vector<float> expected(200 * ys);
  {
    Workspace ws(*m);
    for (std::uint32_t f = 0; f < 200; ++f)
      ASSERT_TRUE(decompress_frame(*m, f, ws, Span<float>(expected.data() + f * ys, ys)).ok());
  }
  std::atomic<int> mismatches{0}, failures{0};
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      Workspace ws(*m, t % 2 ? 16 : 1);
      std::vector<float> y(ys);
      for (int round = 0; round < 3; ++round) {
        for (std::uint32_t f = 0; f < 200; ++f) {
          const std::uint32_t frame = (f * 7 + static_cast<std::uint32_t>(t) * 13) % 200;
          if (!decompress_frame(*m, frame, ws, y).ok()) ++failures;
          if (std::memcmp(y.data(), expected.data() + frame * ys, ys * sizeof(float)) != 0) ++mismatches;
        }
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(mismatches.load(), 0);
}

TEST(Decompress, BadCalls) {
  auto m = test::load_spec(test::small_spec(4, 6, 5, {32}, 9));
  ASSERT_TRUE(m.ok());
  Workspace ws(*m);
  std::vector<float> y(m->pose_size(), -7.0f), x(m->feature_size(), 0.0f), z(m->latent_size(), 0.0f);

  Status s = decompress_frame(*m, 9, ws, y);
  EXPECT_EQ(s.code(), ErrorCode::OutOfRange);
  EXPECT_NE(s.message().find("frame 9 is past the database's 9 frames"), std::string::npos) << s.message();
  EXPECT_EQ(y[0], -7.0f) << "nothing is written on error";

  std::vector<float> short_y(m->pose_size() - 1);
  EXPECT_EQ(decompress_frame(*m, 0, ws, short_y).code(), ErrorCode::InvalidArgument);
  std::vector<float> short_x(m->feature_size() - 1);
  EXPECT_EQ(decompress(*m, short_x, z, ws, y).code(), ErrorCode::InvalidArgument);

  x[2] = std::numeric_limits<float>::quiet_NaN();
  s = decompress(*m, x, z, ws, y);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("x[2] is not a finite number"), std::string::npos) << s.message();
  x[2] = 0.0f;
  z[1] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(decompress(*m, x, z, ws, y).code(), ErrorCode::InvalidArgument);
  z[1] = 0.0f;
  // Finite, but far outside any training data: the result overflows, and is an error, not a pose.
  std::fill(x.begin(), x.end(), std::numeric_limits<float>::max());
  s = decompress(*m, x, z, ws, y);
  EXPECT_EQ(s.code(), ErrorCode::NonFinite) << s.message();
  EXPECT_NE(s.message().find("y row 0 value "), std::string::npos) << s.message();
  std::vector<float> rows_x(3 * x.size(), 0.0f), rows_z(3 * z.size(), 0.0f), rows_y(3 * y.size());
  std::fill(rows_x.begin() + 2 * x.size(), rows_x.end(), -std::numeric_limits<float>::max());
  s = decompress_batch(*m, 3, rows_x, rows_z, ws, rows_y);
  EXPECT_EQ(s.code(), ErrorCode::NonFinite) << s.message();
  EXPECT_NE(s.message().find("y row 2 value "), std::string::npos) << s.message();
  std::fill(x.begin(), x.end(), 0.0f);
  ASSERT_TRUE(decompress(*m, x, z, ws, y).ok());
  // decode_pose takes no NaN either (a pose vector from elsewhere).
  std::vector<float> nan_y = y;
  nan_y[1] = std::numeric_limits<float>::quiet_NaN();
  Pose pose(m->skeleton());
  s = decode_pose(*m, nan_y, pose);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << s.message();
  EXPECT_NE(s.message().find("y[1] is not a finite number"), std::string::npos) << s.message();

  // A workspace built for a smaller model, and an empty one.
  auto small = test::load_spec(test::small_spec(4, 3, 2, {4}, 2));
  ASSERT_TRUE(small.ok());
  Workspace small_ws(*small);
  EXPECT_EQ(decompress_frame(*m, 0, small_ws, y).code(), ErrorCode::WorkspaceTooSmall);
  Workspace empty;
  EXPECT_EQ(decompress_frame(*m, 0, empty, y).code(), ErrorCode::WorkspaceTooSmall);
  // A batch too large to address: an empty workspace, not a small buffer written past its end.
  Workspace huge(*m, std::numeric_limits<std::size_t>::max() / 4);
  EXPECT_EQ(huge.max_batch(), 0u);
  EXPECT_EQ(decompress_frame(*m, 0, huge, y).code(), ErrorCode::WorkspaceTooSmall);
  // A row count whose rows * size overflows is named as such (a wrapped product could match the
  // spans' sizes and pass).
  const std::size_t wrap = std::size_t(1) << (sizeof(std::size_t) * 8 - 1);
  s = decompress_batch(*m, wrap, Span<const float>(), Span<const float>(), ws, Span<float>());
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("do not fit in memory"), std::string::npos) << s.message();

  // A model without a decompressor (a raw pose database).
  tools::ModelSpec raw = test::small_spec(4, 6, 5, {32}, 9);
  raw.networks.clear();
  raw.db_z.reset();
  raw.z_size = 0;
  tools::TensorSpec yt;
  yt.rows = 9;
  yt.cols = raw.y_size;
  yt.f32.assign(std::size_t(9) * raw.y_size, 0.25f);
  raw.db_y = yt;
  auto r = test::load_spec(raw);
  ASSERT_TRUE(r.ok()) << r.status().message();
  s = decompress_frame(*r, 0, ws, y);
  EXPECT_EQ(s.code(), ErrorCode::MissingData);
  EXPECT_NE(s.message().find("has no decompressor"), std::string::npos);
  ASSERT_TRUE(lookup_raw_frame(*r, 8, y).ok());
  EXPECT_EQ(y[0], 0.25f);
  EXPECT_EQ(lookup_raw_frame(*r, 9, y).code(), ErrorCode::OutOfRange);
  EXPECT_EQ(lookup_raw_frame(*m, 0, y).code(), ErrorCode::MissingData);
  std::vector<float> zz(5);
  EXPECT_EQ(database_latent(*r, 0, zz).code(), ErrorCode::MissingData);
}

TEST(Decompress, QuantisedDatabaseRowsDecodeInPlace) {
  tools::ModelSpec s = test::small_spec(12, 5, 4, {16}, 6);
  auto f32 = test::load_spec(s);
  ASSERT_TRUE(f32.ok());
  // The same database as float16 and as int8 (per-column scale and offset).
  tools::ModelSpec h = s, q = s;
  tools::TensorSpec& hx = *h.db_x;
  hx.dtype = tools::SpecDType::F16;
  hx.f16.clear();
  for (float v : hx.f32) {
    // 0.5 * k is exact in half for small k: quantise the test values to those.
    const float r = std::round(v * 2.0f) / 2.0f;
    std::uint16_t bits = r == 0.0f ? 0 : static_cast<std::uint16_t>((r < 0 ? 0x8000 : 0) | 0x3800);  // +-0.5
    if (std::fabs(r) == 1.0f) bits = static_cast<std::uint16_t>((r < 0 ? 0x8000 : 0) | 0x3C00);
    hx.f16.push_back(bits);
  }
  hx.f32.clear();
  tools::TensorSpec& qx = *q.db_x;
  qx.dtype = tools::SpecDType::I8;
  qx.scales_per_row = false;
  qx.scales.assign(qx.cols, 0.5f);
  qx.offsets.assign(qx.cols, 0.25f);
  qx.i8.clear();
  for (float v : qx.f32) qx.i8.push_back(static_cast<std::int8_t>(std::round(v * 2.0f)));
  qx.f32.clear();
  auto mh = test::load_spec(h);
  auto mq = test::load_spec(q);
  ASSERT_TRUE(mh.ok()) << mh.status().message();
  ASSERT_TRUE(mq.ok()) << mq.status().message();
  Workspace ws(*f32);
  std::vector<float> x(27), zz(4), y(f32->pose_size()), y2(f32->pose_size());
  for (std::uint32_t f = 0; f < 6; ++f) {
    ASSERT_TRUE(database_features(*mq, f, x).ok());
    for (std::uint32_t c = 0; c < 27; ++c) EXPECT_FLOAT_EQ(x[c], 0.25f + 0.5f * float(qx.i8[f * 27 + c]));
    ASSERT_TRUE(database_latent(*mq, f, zz).ok());
    ASSERT_TRUE(decompress(*f32, x, zz, ws, y).ok());
    ASSERT_TRUE(decompress_frame(*mq, f, ws, y2).ok());
    EXPECT_EQ(y, y2);
    ASSERT_TRUE(database_features(*mh, f, x).ok());
    for (float v : x) EXPECT_TRUE(v == 0.0f || std::fabs(v) == 0.5f || std::fabs(v) == 1.0f) << v;
  }
}
