// Trainer golden vectors: the runtime reproduces PyTorch's outputs for a model the real exporter
// wrote, and the trainer's forward kinematics of pose vectors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "test_util.h"

using namespace lmm;

TEST(Golden, RuntimeReproducesPyTorchOnEveryPath) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  const std::string base = test::golden_dir() + "/torch_decompressor";
  const std::vector<float> in = test::read_floats(base + ".in.f32");
  const std::vector<float> outnorm = test::read_floats(base + ".outnorm.f32");
  const std::vector<float> ystd = test::read_floats(base + ".ystd.f32");
  ASSERT_FALSE(in.empty());
  for (KernelPath path : available_kernel_paths()) {
    SCOPED_TRACE(kernel_path_name(path));
    auto m = test::load_on_path(base + ".lmm", path);
    ASSERT_TRUE(m.ok()) << m.status().message();
    const std::size_t xs = m->feature_size(), zs = m->latent_size(), ys = m->pose_size();
    ASSERT_EQ(ystd.size(), ys);
    const std::size_t rows = in.size() / (xs + zs);
    ASSERT_EQ(outnorm.size(), rows * ys);
    const std::vector<float> mean = test::read_floats(base + ".out.f32");
    Workspace ws(*m, rows);
    std::vector<float> x, z, y(rows * ys);
    for (std::size_t r = 0; r < rows; ++r) {
      x.insert(x.end(), in.begin() + static_cast<std::ptrdiff_t>(r * (xs + zs)),
               in.begin() + static_cast<std::ptrdiff_t>(r * (xs + zs) + xs));
      z.insert(z.end(), in.begin() + static_cast<std::ptrdiff_t>(r * (xs + zs) + xs),
               in.begin() + static_cast<std::ptrdiff_t>((r + 1) * (xs + zs)));
    }
    ASSERT_TRUE(decompress_batch(*m, rows, x, z, ws, y).ok());
    std::vector<float> single(ys);
    for (std::size_t r = 0; r < rows; ++r) {
      ASSERT_TRUE(
          decompress(*m, Span<const float>(x.data() + r * xs, xs), Span<const float>(z.data() + r * zs, zs), ws, single)
              .ok());
      for (std::size_t k = 0; k < ys; ++k) {
        // In normalised units: (y - torch_y) / std, where torch_y = torch_norm * std + mean.
        const float torch_y = mean[r * ys + k];
        EXPECT_NEAR((y[r * ys + k] - torch_y) / ystd[k], 0.0f, 1e-4f) << "batch row " << r << " output " << k;
        EXPECT_NEAR((single[k] - torch_y) / ystd[k], 0.0f, 1e-4f) << "row " << r << " output " << k;
      }
    }
  }
}

TEST(Golden, DecodePoseMatchesTheTrainersForwardKinematics) {
  const std::string base = test::golden_dir() + "/pose_fk";
  auto m = Model::load_file(base + ".lmm");
  ASSERT_TRUE(m.ok()) << m.status().message();
  const std::vector<float> y = test::read_floats(base + ".y.f32");
  const std::vector<float> gpos = test::read_floats(base + ".gpos.f32");
  const std::vector<float> grot = test::read_floats(base + ".grot.f32");
  const std::size_t ys = m->pose_size(), joints = m->skeleton().joint_count();
  ASSERT_GT(joints, 5u);
  const std::size_t rows = y.size() / ys;
  ASSERT_EQ(gpos.size(), rows * joints * 3);
  ASSERT_EQ(grot.size(), rows * joints * 4);
  Pose pose(m->skeleton());
  for (std::size_t r = 0; r < rows; ++r) {
    ASSERT_TRUE(decode_pose(*m, Span<const float>(y.data() + r * ys, ys), pose).ok());
    for (std::size_t j = 0; j < joints; ++j)
      test::expect_near_trainer_fk(pose.global_positions[j], pose.global_rotations[j], &gpos[(r * joints + j) * 3],
                                   &grot[(r * joints + j) * 4], r, j);
  }
}

// Latents at key frames: every frame's z is the trainer's bit for bit (the integer fields read
// exactly, then the same float operations in the same order), and decompressing a frame is
// decompressing (x, that z) plus the frame's pose correction, the trainer's to the bit, on every
// kernel path.
TEST(Golden, KeyedLatentsAreTheTrainersBitForBit) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  std::ifstream index(test::golden_dir() + "/keys.txt");
  std::string name, interpolation;
  std::uint32_t stride = 0, keys = 0, cases = 0;
  while (index >> name >> stride >> interpolation >> keys) {
    SCOPED_TRACE(name);
    ++cases;
    const std::string base = test::golden_dir() + "/" + name;
    const std::vector<float> golden = test::read_floats(base + ".z.f32");
    const std::vector<float> fix = test::read_floats(base + ".fix.f32");
    for (KernelPath path : available_kernel_paths()) {
      SCOPED_TRACE(kernel_path_name(path));
      auto m = test::load_on_path(base + ".lmm", path);
      ASSERT_TRUE(m.ok()) << m.status().message();
      const LatentKeysInfo& k = m->database().z_keys;
      ASSERT_TRUE(k.present);
      EXPECT_FALSE(m->database().z.present);
      EXPECT_EQ(m->database().y_corrections.entries, 4u);  // frame 7 twice
      EXPECT_EQ(m->database().y_corrections.frames, 3u);
      EXPECT_EQ(k.stride, stride);
      EXPECT_EQ(k.keys, keys);
      EXPECT_STREQ(interpolation_name(k.interpolation), interpolation.c_str());
      const std::size_t zs = m->latent_size(), xs = m->feature_size(), frames = m->database().frames;
      ASSERT_EQ(golden.size(), frames * zs);
      Workspace ws(*m);
      std::vector<float> z(zs), x(xs), y(m->pose_size()), expected(m->pose_size());
      for (std::uint32_t f = 0; f < frames; ++f) {
        ASSERT_TRUE(database_latent(*m, f, z).ok());
        for (std::size_t d = 0; d < zs; ++d) ASSERT_EQ(z[d], golden[f * zs + d]) << "frame " << f << " dim " << d;
        ASSERT_TRUE(database_features(*m, f, x).ok());
        ASSERT_TRUE(decompress(*m, x, z, ws, expected).ok());
        ASSERT_TRUE(decompress_frame(*m, f, ws, y).ok());
        for (std::size_t e = 0; e < fix.size() / (1 + y.size()); ++e) {  // the frame's corrections, in order
          const float* row = fix.data() + e * (1 + y.size());
          if (std::uint32_t(row[0]) != f) continue;
          for (std::size_t i = 0; i < y.size(); ++i) expected[i] = expected[i] + row[1 + i];
        }
        for (std::size_t i = 0; i < y.size(); ++i) ASSERT_EQ(y[i], expected[i]) << "frame " << f << " value " << i;
      }
    }
  }
  EXPECT_EQ(cases, 3u);
}
