// The micro runtime (lmm/micro.h) on the host: the golden vectors on both kernels (int8 bit for
// bit), agreement with the full runtime, no allocation, every misuse an error code, and its
// loader held to the full one on valid and corrupted files. The same golden vectors run on a
// Cortex-M7 under qemu (tests/micro, ./run cross cortex-m7).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lmm/lmm.h"
#include "lmm/micro.h"
#include "test_util.h"

extern std::size_t lmm_test_allocations() noexcept;

using namespace lmm;

namespace {

// A file's bytes in a buffer that starts on a 64-byte boundary (as a flash array would).
struct Bytes {
  std::vector<std::uint8_t> storage;
  std::size_t offset = 0, size = 0;
  const std::uint8_t* data() const { return storage.data() + offset; }
  Span<const std::uint8_t> span() const { return Span<const std::uint8_t>(data(), size); }
};

Bytes aligned(const std::vector<std::uint8_t>& v) {
  Bytes b;
  b.storage.resize(v.size() + 64);
  b.offset = (64 - reinterpret_cast<std::uintptr_t>(b.storage.data()) % 64) % 64;
  b.size = v.size();
  if (!v.empty()) std::memcpy(b.storage.data() + b.offset, v.data(), v.size());
  return b;
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

constexpr micro::Kernel kKernels[] = {micro::Kernel::Scalar, micro::Kernel::Dsp};

}  // namespace

TEST(Micro, GoldenVectorsOnBothKernels) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  const std::vector<test::GoldenCase> cases = test::golden_cases();
  ASSERT_GE(cases.size(), 8u);
  int int8_cases = 0;
  for (const test::GoldenCase& c : cases) {
    NetworkRole role = NetworkRole::Decompressor;
    ASSERT_TRUE(test::role_named(c.role, &role)) << c.name;
    const std::string base = test::golden_dir() + "/" + c.name;
    const Bytes file = aligned(read_file(base + ".lmm"));
    const std::vector<float> in = test::read_floats(base + ".in.f32");
    const std::vector<float> expected = test::read_floats(base + ".out.f32");
    const bool torch = c.name.rfind("torch_", 0) == 0;
    const std::vector<float> ystd = torch ? test::read_floats(base + ".ystd.f32") : std::vector<float>();
    ASSERT_EQ(in.size(), c.rows * c.inputs) << c.name;
    ASSERT_EQ(expected.size(), c.rows * c.outputs) << c.name;
    const bool int8 = c.name.rfind("int8_", 0) == 0;
    int8_cases += int8;
    for (micro::Kernel kernel : kKernels) {
      SCOPED_TRACE(c.name + " on " + micro::kernel_name(kernel));
      micro::Model m;
      const micro::Error e = micro::load(file.span(), &m, kernel);
      ASSERT_TRUE(e.ok()) << e.message;
      EXPECT_EQ(m.kernel, kernel);
      std::vector<float> ws(micro::workspace_floats(m, role)), out(c.outputs);
      for (std::size_t r = 0; r < c.rows; ++r) {
        ASSERT_TRUE(micro::evaluate(m, role, Span<const float>(in.data() + r * c.inputs, c.inputs), out, ws).ok());
        const float* want = expected.data() + r * c.outputs;
        if (int8) {
          EXPECT_EQ(std::memcmp(out.data(), want, c.outputs * sizeof(float)), 0) << "row " << r;
          continue;
        }
        for (std::size_t o = 0; o < c.outputs; ++o) {
          if (torch)  // in normalised units, as test_golden.cpp
            ASSERT_NEAR((out[o] - want[o]) / ystd[o], 0.0f, 1e-4f) << "row " << r << " output " << o;
          else
            ASSERT_NEAR(out[o], want[o], 1e-4 * std::max(1.0f, std::fabs(want[o]))) << "row " << r << " output " << o;
        }
      }
    }
  }
  EXPECT_GE(int8_cases, 4);
}

// An int8 model with a database (odd sizes, a float32 first layer before int8 ones, and
// outputs paired by the dsp kernel with one left over): every frame, against the full runtime.
TEST(Micro, DatabaseFramesAgreeWithTheFullRuntime) {
  tools::ModelSpec spec = test::small_spec(7, 6, 5, {37, 19}, 12);
  const tools::LayerSpec first = spec.networks[0].layers[0];
  test::quantise_spec(spec);
  const tools::ModelSpec all_int8 = spec;
  spec.networks[0].layers[0] = first;
  for (const tools::ModelSpec* s : {&all_int8, static_cast<const tools::ModelSpec*>(&spec)}) {
    const Bytes file = aligned(tools::serialize(*s));
    auto full = Model::load_borrowed(file.span(), {}, "test.lmm");
    ASSERT_TRUE(full.ok()) << full.status().message();
    Workspace ws(*full, 1);
    std::vector<float> want(full->pose_size()), ref(full->pose_size());
    for (micro::Kernel kernel : kKernels) {
      micro::Model m;
      ASSERT_TRUE(micro::load(file.span(), &m, kernel).ok());
      EXPECT_EQ(m.frames, 12u);
      EXPECT_EQ(m.joint_count, 6u);
      EXPECT_EQ(m.pose_size, full->pose_size());
      std::vector<float> mws(micro::workspace_floats(m)), y(m.pose_size), x(m.feature_size), z(m.latent_size);
      for (std::uint32_t f = 0; f < m.frames; ++f) {
        ASSERT_TRUE(micro::decompress_frame(m, f, y, mws).ok());
        ASSERT_TRUE(database_features(*full, f, x).ok());
        ASSERT_TRUE(database_latent(*full, f, z).ok());
        ASSERT_TRUE(reference_evaluate(
                        *full, NetworkRole::Decompressor,
                        [&] {
                          std::vector<float> xz(x);
                          xz.insert(xz.end(), z.begin(), z.end());
                          return xz;
                        }(),
                        ref)
                        .ok());
        ASSERT_TRUE(decompress_frame(*full, f, ws, want).ok());
        for (std::size_t k = 0; k < y.size(); ++k) {
          if (s == &all_int8) {  // all int8: the reference's arithmetic exactly
            ASSERT_EQ(y[k], ref[k]) << micro::kernel_name(kernel) << " frame " << f << " value " << k;
          } else {  // a float32 layer first: sums round per implementation (test_int8.cpp)
            ASSERT_NEAR(y[k], ref[k], 0.02f * (1.0f + std::fabs(ref[k]))) << "frame " << f << " value " << k;
          }
          ASSERT_NEAR(y[k], want[k], 0.02f * (1.0f + std::fabs(want[k])));
        }
        std::vector<float> y2(m.pose_size);
        ASSERT_TRUE(micro::decompress(m, x, z, y2, mws).ok());
        EXPECT_EQ(std::memcmp(y.data(), y2.data(), y.size() * sizeof(float)), 0);
      }
    }
  }
}

TEST(Micro, LoadingAndRunningNeverAllocate) {
  tools::ModelSpec spec = test::small_spec(3, 5, 4, {16}, 6);
  test::quantise_spec(spec);
  const Bytes file = aligned(tools::serialize(spec));
  micro::Model m;
  std::vector<float> ws(4096), y(512);
  const std::size_t before = lmm_test_allocations();
  ASSERT_TRUE(micro::load(file.span(), &m).ok());
  const std::size_t n = micro::workspace_floats(m);
  ASSERT_LE(n, ws.size());
  ASSERT_TRUE(micro::decompress_frame(m, 2, Span<float>(y.data(), m.pose_size), Span<float>(ws.data(), n)).ok());
  EXPECT_FALSE(micro::decompress_frame(m, 99, Span<float>(y.data(), m.pose_size), ws).ok());
  micro::Transform joints[5];
  ASSERT_TRUE(micro::decode_pose(m, Span<const float>(y.data(), m.pose_size), joints).ok());
  EXPECT_EQ(lmm_test_allocations(), before);
}

TEST(Micro, EveryMisuseIsAnErrorCode) {
  tools::ModelSpec spec = test::small_spec(5, 4, 3, {16}, 4);
  const std::vector<std::uint8_t> bytes = tools::serialize(spec);
  const Bytes file = aligned(bytes);
  micro::Model m;
  EXPECT_EQ(micro::load(file.span(), nullptr).code, ErrorCode::InvalidArgument);
  EXPECT_EQ(micro::load(Span<const std::uint8_t>(), &m).code, ErrorCode::Truncated);
  EXPECT_EQ(micro::load(Span<const std::uint8_t>(file.data() + 1, file.size - 1), &m).code,
            ErrorCode::InvalidArgument);  // misaligned
  EXPECT_EQ(micro::load(Span<const std::uint8_t>(file.data(), 8), &m).code, ErrorCode::Truncated);
  EXPECT_EQ(micro::load(Span<const std::uint8_t>(file.data(), file.size - 4), &m).code, ErrorCode::Truncated);
  std::vector<std::uint8_t> wrong = bytes;
  wrong[8] = 'X';
  EXPECT_EQ(micro::load(aligned(wrong).span(), &m).code, ErrorCode::WrongIdentifier);
  EXPECT_EQ(m.root, nullptr) << "a failed load leaves the model empty";
  EXPECT_EQ(micro::load(file.span(), &m, static_cast<micro::Kernel>(7)).code, ErrorCode::Unsupported);

  ASSERT_TRUE(micro::load(file.span(), &m).ok());
  EXPECT_STREQ(micro::kernel_name(m.kernel), micro::target_has_dsp() ? "dsp" : "scalar");
  std::vector<float> ws(micro::workspace_floats(m)), y(m.pose_size), x(m.feature_size), z(m.latent_size);
  EXPECT_EQ(micro::workspace_floats(m, NetworkRole::Stepper), 0u);
  EXPECT_EQ(micro::network_shape(m, NetworkRole::Stepper).inputs, 0u);
  EXPECT_EQ(micro::network_shape(m, NetworkRole::Decompressor).inputs, m.feature_size + m.latent_size);
  EXPECT_EQ(micro::network_shape(m, NetworkRole::Decompressor).outputs, m.pose_size);
  EXPECT_TRUE(micro::decompress(m, x, z, y, ws).ok());
  EXPECT_EQ(micro::decompress(m, x, z, y, Span<float>(ws.data(), ws.size() - 1)).code, ErrorCode::WorkspaceTooSmall);
  EXPECT_EQ(micro::decompress(m, Span<const float>(x.data(), x.size() - 1), z, y, ws).code, ErrorCode::InvalidArgument);
  EXPECT_EQ(micro::decompress(m, x, z, Span<float>(y.data(), y.size() - 1), ws).code, ErrorCode::InvalidArgument);
  x[1] = std::nanf("");
  const micro::Error nan = micro::decompress(m, x, z, y, ws);
  EXPECT_EQ(nan.code, ErrorCode::InvalidArgument);
  EXPECT_NE(std::string(nan.message).find("NaN"), std::string::npos) << nan.message;
  std::fill(x.begin(), x.end(), 3e38f);  // finite, far outside the data: overflows
  EXPECT_EQ(micro::decompress(m, x, z, y, ws).code, ErrorCode::NonFinite);
  EXPECT_EQ(micro::evaluate(m, NetworkRole::Stepper, x, y, ws).code, ErrorCode::MissingData);
  EXPECT_EQ(micro::decompress_frame(m, 4, y, ws).code, ErrorCode::OutOfRange);
  EXPECT_EQ(micro::decompress_frame(micro::Model{}, 0, y, ws).code, ErrorCode::MissingData);

  tools::ModelSpec bad = spec;
  bad.networks[0].layers[0].bias[2] = std::nanf("");
  const micro::Error e = micro::load(aligned(tools::serialize(bad)).span(), &m);
  EXPECT_EQ(e.code, ErrorCode::InvalidModel);
  EXPECT_EQ(e.network, static_cast<int>(NetworkRole::Decompressor));
  EXPECT_EQ(e.layer, 1);
  EXPECT_NE(std::string(e.message).find("bias"), std::string::npos) << e.message;
}

// The two loaders on thousands of corrupted files: whatever the full loader accepts, the micro
// loader accepts too, and what the micro loader accepts runs (under the sanitizers in CI: without
// reading outside the buffer). The micro loader may accept more: it does not read the skeleton's
// names or the layouts' segments.
TEST(Micro, LoaderAgreesWithTheFullLoaderOnCorruptedFiles) {
  tools::ModelSpec spec = test::small_spec(9, 5, 4, {24}, 6);
  test::quantise_spec(spec);
  const std::vector<std::uint8_t> good = tools::serialize(spec);
  std::mt19937 rng(1234);
  int full_ok = 0, micro_ok = 0;
  std::vector<float> ws(8192), y(4096);
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<std::uint8_t> bytes = good;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) bytes[rng() % bytes.size()] = static_cast<std::uint8_t>(rng());
    const Bytes file = aligned(bytes);
    const bool full = Model::load_borrowed(file.span(), {}, "corrupt.lmm").ok();
    micro::Model m;
    const bool mic = micro::load(file.span(), &m).ok();
    full_ok += full;
    micro_ok += mic;
    if (full) {
      ASSERT_TRUE(mic) << "trial " << trial << ": the full loader accepts what the micro loader refuses";
    }
    if (mic && m.has(NetworkRole::Decompressor) && m.frames > 0 && micro::workspace_floats(m) <= ws.size() &&
        m.pose_size <= y.size())
      (void)micro::decompress_frame(m, 0, Span<float>(y.data(), m.pose_size), ws);
  }
  EXPECT_GT(full_ok, 10) << "too few corrupted files still valid to compare anything";
  std::printf("corrupted files accepted: full loader %d, micro loader %d of 3000\n", full_ok, micro_ok);
  RecordProperty("full_accepted", full_ok);
  RecordProperty("micro_accepted", micro_ok);
}

// micro::decode_pose against the trainer's forward kinematics (the golden pose_fk case, as
// test_golden.cpp holds lmm::decode_pose to it) and against lmm::decode_pose itself, bit for bit.
TEST(Micro, DecodePoseMatchesTheTrainerAndTheFullRuntime) {
  const std::string base = test::golden_dir() + "/pose_fk";
  const Bytes file = aligned(read_file(base + ".lmm"));
  micro::Model m;
  const micro::Error e = micro::load(file.span(), &m);
  ASSERT_TRUE(e.ok()) << e.message;
  auto full = Model::load_borrowed(file.span(), {}, "pose_fk.lmm");
  ASSERT_TRUE(full.ok()) << full.status().message();
  const std::vector<float> y = test::read_floats(base + ".y.f32");
  const std::vector<float> gpos = test::read_floats(base + ".gpos.f32");
  const std::vector<float> grot = test::read_floats(base + ".grot.f32");
  const std::size_t ys = m.pose_size, joints = m.joint_count;
  ASSERT_GT(joints, 5u);
  ASSERT_EQ(gpos.size(), y.size() / ys * joints * 3);
  std::vector<micro::Transform> t(joints);
  Pose pose(full->skeleton());
  for (std::size_t r = 0; r < y.size() / ys; ++r) {
    const Span<const float> row(y.data() + r * ys, ys);
    ASSERT_TRUE(micro::decode_pose(m, row, t).ok());
    ASSERT_TRUE(decode_pose(*full, row, pose).ok());
    for (std::size_t j = 0; j < joints; ++j) {
      test::expect_near_trainer_fk(t[j].position, t[j].rotation, &gpos[(r * joints + j) * 3],
                                   &grot[(r * joints + j) * 4], r, j);
      // The same arithmetic: equal floats (no NaN here).
      const Vec3 &a = t[j].position, &b = pose.global_positions[j];
      const Quat &p = t[j].rotation, &q = pose.global_rotations[j];
      EXPECT_TRUE(a.x == b.x && a.y == b.y && a.z == b.z) << "joint " << j;
      EXPECT_TRUE(p.w == q.w && p.x == q.x && p.y == q.y && p.z == q.z) << "joint " << j;
    }
  }
  std::vector<float> bad(y.begin(), y.begin() + static_cast<std::ptrdiff_t>(ys));
  EXPECT_EQ(micro::decode_pose(m, Span<const float>(bad.data(), ys - 1), t).code, ErrorCode::InvalidArgument);
  EXPECT_EQ(micro::decode_pose(m, bad, Span<micro::Transform>(t.data(), joints - 1)).code, ErrorCode::InvalidArgument);
  bad[0] = std::nanf("");
  EXPECT_EQ(micro::decode_pose(m, bad, t).code, ErrorCode::InvalidArgument);
  // A model whose y layout lacks the rotations cannot decode.
  tools::ModelSpec spec = test::small_spec(2, 4, 3, {8}, 0);
  for (auto& seg : spec.y_segments)
    if (seg.name == "local_rotation_xform_xy") seg.name = "renamed";
  micro::Model no_rotations;
  ASSERT_TRUE(micro::load(aligned(tools::serialize(spec)).span(), &no_rotations).ok());
  EXPECT_EQ(no_rotations.pose_rotations, -1);
  std::vector<float> y4(no_rotations.pose_size);
  std::vector<micro::Transform> t4(no_rotations.joint_count);
  EXPECT_EQ(micro::decode_pose(no_rotations, y4, t4).code, ErrorCode::MissingData);
}
