// The loader on good and bad input: every failure is a Status with a message naming what is
// wrong; nothing crashes (run under ASan/UBSan with ./run test --sanitize).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "test_util.h"

using namespace lmm;
using lmm::test::load_bytes;
using lmm::test::load_spec;
using lmm::test::small_spec;

namespace {

void expect_error(const Result<Model>& r, ErrorCode code, const std::string& fragment) {
  ASSERT_FALSE(r.ok()) << "expected " << error_code_name(code);
  EXPECT_EQ(r.status().code(), code) << r.status().message();
  EXPECT_NE(r.status().message().find(fragment), std::string::npos)
      << "message '" << r.status().message() << "' lacks '" << fragment << "'";
}

// The database's x stored as int8 (all 3s, scale 0.1 per column).
tools::TensorSpec& store_x_as_int8(tools::ModelSpec& s) {
  tools::TensorSpec& x = *s.db_x;
  x.dtype = tools::SpecDType::I8;
  x.i8.assign(x.f32.size(), 3);
  x.f32.clear();
  x.scales_per_row = false;
  x.scales.assign(x.cols, 0.1f);
  return x;
}

std::string temp_path(const char* name) {
  return std::string(::testing::TempDir()) + "/" + name + "_" + std::to_string(::getpid());
}

}  // namespace

TEST(Format, ValidModelLoadsAndDescribesItself) {
  auto m = load_spec(small_spec(3, 5, 4, {16, 8}, 7));
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->format_version(), 1u);
  EXPECT_EQ(m->skeleton().joint_count(), 5u);
  std::uint32_t feature_size = 0, pose_size = 0;  // from schemas/layouts.json
  tools::feature_segments(&feature_size);
  tools::pose_segments(5, &pose_size);
  EXPECT_EQ(m->feature_size(), feature_size);
  EXPECT_EQ(m->pose_size(), pose_size);
  EXPECT_EQ(m->latent_size(), 4u);
  ASSERT_EQ(m->networks().size(), 1u);
  const NetworkInfo* d = m->network(NetworkRole::Decompressor);
  ASSERT_NE(d, nullptr);
  ASSERT_EQ(d->layers.size(), 3u);
  EXPECT_EQ(d->inputs(), 31u);
  EXPECT_EQ(d->outputs(), m->pose_size());
  EXPECT_EQ(d->layers[0].activation, Activation::ReLU);
  EXPECT_EQ(d->layers[2].activation, Activation::None);
  EXPECT_EQ(d->multiply_adds(), 31u * 16 + 16 * 8 + 8 * 68);
  EXPECT_EQ(m->database().frames, 7u);
  EXPECT_EQ(m->database().x.bytes, 7u * 27 * 4);
  EXPECT_FALSE(m->database().y.present);
  EXPECT_EQ(m->network(NetworkRole::Compressor), nullptr);
  EXPECT_EQ(m->producer(), "lmm tests");
  EXPECT_TRUE(kernel_path_available(m->kernel_path()));
}

TEST(Format, LoadsFromFileAndFromMemoryAlike) {
  const std::string path = temp_path("model.lmm");
  ASSERT_TRUE(tools::write_model_file(path, small_spec()).ok());
  auto a = Model::load_file(path);
  ASSERT_TRUE(a.ok()) << a.status().message();
  auto b = load_spec(small_spec());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a->file_bytes(), b->file_bytes());
  std::remove(path.c_str());
}

TEST(Format, MissingFileDirectoryAndEmptyFile) {
  expect_error(Model::load_file("/nonexistent/dir/model.lmm"), ErrorCode::IoError, "/nonexistent/dir/model.lmm");
  expect_error(Model::load_file(::testing::TempDir()), ErrorCode::IoError, "is a directory");
  const std::string empty = temp_path("empty.lmm");
  std::FILE* f = std::fopen(empty.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fclose(f);
  expect_error(Model::load_file(empty), ErrorCode::Truncated, "empty");
  std::remove(empty.c_str());
  expect_error(load_bytes({}), ErrorCode::Truncated, "empty");
#if !defined(_WIN32)  // Windows has no FIFOs in its file system (its named pipes are \\.\pipe\)
  // A FIFO with no writer would block fopen for ever: refused before it is opened.
  const std::string fifo = temp_path("fifo.lmm");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_error(Model::load_file(fifo), ErrorCode::IoError, "is not a regular file");
  std::remove(fifo.c_str());
#endif
}

TEST(Format, WrongIdentifier) {
  tools::ModelSpec s = small_spec();
  s.identifier = "XXXX";
  expect_error(load_spec(s), ErrorCode::WrongIdentifier, "not an lmm model");
  std::vector<std::uint8_t> text(64, 'a');
  expect_error(load_bytes(text), ErrorCode::WrongIdentifier, "not an lmm model");
}

TEST(Format, FutureVersionIsRefusedExplicitly) {
  tools::ModelSpec s = small_spec();
  s.format_version = kFormatVersion + 1;
  expect_error(load_spec(s), ErrorCode::UnsupportedVersion, "newer than this runtime");
  s.format_version = 0;
  expect_error(load_spec(s), ErrorCode::CorruptFile, "format_version");
}

TEST(Format, EveryTruncationIsRejected) {
  const std::vector<std::uint8_t> bytes = tools::serialize(small_spec(5, 3, 2, {4}, 2));
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    auto r = load_bytes(cut);
    ASSERT_FALSE(r.ok()) << "a model cut to " << n << " of " << bytes.size() << " bytes loaded";
    ASSERT_TRUE(r.status().code() == ErrorCode::Truncated || r.status().code() == ErrorCode::WrongIdentifier)
        << n << ": " << r.status().to_string();
  }
  std::vector<std::uint8_t> longer = bytes;
  longer.push_back(0);
  expect_error(load_bytes(longer), ErrorCode::CorruptFile, "unexpected bytes");
}

TEST(Format, RandomByteFlipsNeverCrash) {
  const std::vector<std::uint8_t> bytes = tools::serialize(small_spec(6, 4, 3, {8}, 3));
  std::mt19937 rng(1234);
  int rejected = 0;
  for (int trial = 0; trial < 600; ++trial) {
    std::vector<std::uint8_t> bad = bytes;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(0, bad.size() - 1)(rng);
      bad[at] = static_cast<std::uint8_t>(bad[at] ^ (1u << std::uniform_int_distribution<int>(0, 7)(rng)));
    }
    auto r = load_bytes(bad);
    if (!r.ok()) {
      ++rejected;
      EXPECT_FALSE(r.status().message().empty());
      continue;
    }
    // A flip that left a valid model (a weight changed, say) must still decompress safely.
    Workspace ws(*r, 2);
    std::vector<float> y(r->pose_size());
    if (r->database().present && r->database().x.present && r->database().z.present && r->database().frames > 0) {
      (void)decompress_frame(*r, 0, ws, y);
    }
    Pose pose(r->skeleton());
    (void)decode_pose(*r, y, pose);
  }
  EXPECT_GT(rejected, 100);
}

TEST(Format, MismatchedLayerSizes) {
  tools::ModelSpec s = small_spec(1, 4, 3, {16, 8});
  s.networks[0].layers[1].inputs = 15;
  s.networks[0].layers[1].weight.cols = 15;
  s.networks[0].layers[1].weight.f32.resize(std::size_t{15} * 8);
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 2: takes 15 inputs but layer 1 gives 16");

  s = small_spec(1, 4, 3, {16, 8});
  s.networks[0].layers[1].weight.f32.resize(100);
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 2: weights have 100 values, expected 128");

  s = small_spec();
  s.networks[0].layers[0].bias.pop_back();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 1: bias has 15 values, expected 16");

  s = small_spec();
  s.z_size = 4;  // the network still takes 27 + 3
  expect_error(load_spec(s), ErrorCode::InvalidModel, "expected 31 (features + latent)");

  s = small_spec();
  s.networks[0].input_std.pop_back();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor input std has 29 values, expected 30");
}

TEST(Format, NonFiniteValues) {
  tools::ModelSpec s = small_spec();
  s.networks[0].layers[1].weight.f32[7] = std::numeric_limits<float>::quiet_NaN();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 2: weights: value 7 is nan");

  s = small_spec();
  s.networks[0].layers[0].bias[2] = std::numeric_limits<float>::infinity();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 1: bias: value 2 is inf");

  s = small_spec();
  s.db_x->f32[11] = std::numeric_limits<float>::quiet_NaN();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "database x: value 11");

  s = small_spec();
  s.networks[0].output_mean[0] = std::numeric_limits<float>::quiet_NaN();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor output mean");
}

TEST(Format, ScalesMustBePositiveAndFinite) {
  tools::ModelSpec s = small_spec();
  s.networks[0].input_std[3] = 0.0f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor input std 3 is 0");

  for (float bad : {0.0f, -0.5f, std::numeric_limits<float>::quiet_NaN()}) {
    s = small_spec();
    store_x_as_int8(s).scales[5] = bad;
    expect_error(load_spec(s), ErrorCode::InvalidModel, "database x: scale 5 is");
  }

  s = small_spec();
  tools::LayerSpec& l = s.networks[0].layers[0];
  for (tools::LayerSpec& layer : s.networks[0].layers) {
    layer.weight.dtype = tools::SpecDType::I8;
    layer.weight.i8.assign(layer.weight.f32.size(), 1);
    layer.weight.f32.clear();
    layer.weight.scales.assign(layer.outputs, 0.01f);
    layer.quantised_input = true;
    layer.input_scale = 0.05f;
    layer.input_qmin = -127;
    layer.input_qmax = 127;
  }
  ASSERT_TRUE(load_spec(s).ok()) << load_spec(s).status().message();
  l.weight.scales[4] = -1.0f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 1: weights: scale 4 is -1");
  // Finite one by one, but their products overflow (1e38) or their quotients do (1e-45).
  for (float bad : {1e38f, 1e-45f, 2e12f, 5e-13f}) {
    l.weight.scales[4] = bad;
    expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor layer 1: weights: scale 4 is");
    l.weight.scales[4] = 0.01f;
    l.input_scale = bad;
    expect_error(load_spec(s), ErrorCode::InvalidModel, "input activation scale is");
    l.input_scale = 0.05f;
  }
  l.weight.scales[4] = 1e12f;  // the bounds themselves are in
  l.input_scale = 1e-12f;
  ASSERT_TRUE(load_spec(s).ok()) << load_spec(s).status().message();
  l.weight.scales[4] = 0.01f;
  l.input_scale = 0.0f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "input activation scale is 0");
  l.input_scale = 0.05f;
  l.quantised_input = false;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "int8 weights need an input activation scale");
}

TEST(Format, ScalesStdsAndMeansStayWhereTheirProductsAreFinite) {
  for (float bad : {1e38f, 1e-45f}) {
    tools::ModelSpec s = small_spec();
    s.networks[0].input_std[3] = bad;
    expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor input std 3 is");
    s = small_spec();
    s.networks[0].output_std[2] = bad;
    expect_error(load_spec(s), ErrorCode::InvalidModel,
                 "decompressor output std 2 is " + std::string(bad > 1 ? "1e+38" : "1.4013e-45") +
                     ", expected 0 or a number in [1e-12, 1e+12]");
  }
  tools::ModelSpec s = small_spec();
  s.networks[0].output_std[2] = 0.0f;  // "always the mean"
  ASSERT_TRUE(load_spec(s).ok()) << load_spec(s).status().message();
  s.networks[0].input_mean[1] = -3e12f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor input mean: value 1 is -3e+12");

  s = small_spec();
  tools::TensorSpec& x = store_x_as_int8(s);
  x.offsets.assign(x.cols, 0.0f);
  ASSERT_TRUE(load_spec(s).ok()) << load_spec(s).status().message();
  x.offsets[4] = 1e38f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "database x offsets: value 4 is 1e+38");
}

TEST(Format, SkeletonMustBeATree) {
  tools::ModelSpec s = small_spec();
  s.parents[2] = 3;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "joint 2 (joint2) has parent 3");
  s = small_spec();
  s.parents[0] = 0;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "root joint has parent 0");
  s = small_spec();
  s.offsets.pop_back();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "skeleton: has 11 offset values, expected 12");
  s = small_spec();
  s.fps = 0.0f;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "fps is 0");
  s = small_spec();
  s.left_foot = 9;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "left_foot joint index 9");
}

TEST(Format, DatabaseLengthsMatchFrames) {
  tools::ModelSpec s = small_spec();
  s.db_z->f32.pop_back();
  expect_error(load_spec(s), ErrorCode::InvalidModel, "database z have 14 values, expected 15");
  s = small_spec();
  s.db_x->rows = 6;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "database x: shape is 6 x 27, expected 5 x 27");
  s = small_spec();
  s.clips = {{"a", 2, 9}};
  expect_error(load_spec(s), ErrorCode::InvalidModel, "database clip 0: frames [2, 9)");
}

TEST(Format, LayoutSegmentsStayInside) {
  tools::ModelSpec s = small_spec();
  s.y_segments.back().size = 3;
  expect_error(load_spec(s), ErrorCode::InvalidModel, "y layout: segment 'contacts'");
  s = small_spec();
  s.x_segments.push_back(s.x_segments.front());
  expect_error(load_spec(s), ErrorCode::InvalidModel, "appears twice");
}

TEST(Format, DuplicateNetworkAndMixedDtypes) {
  tools::ModelSpec s = small_spec();
  s.networks.push_back(s.networks[0]);
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor: appears twice");
}

TEST(Format, ForcedKernelPathMustBeAvailable) {
  LoadOptions o;
  o.kernel_path = KernelPath::Scalar;
  auto m = load_spec(small_spec(), o);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->kernel_path(), KernelPath::Scalar);
#if defined(__x86_64__)
  o.kernel_path = KernelPath::NEON;
  expect_error(load_spec(small_spec(), o), ErrorCode::Unsupported, "neon");
#endif
}

TEST(Format, KernelPathNamesRoundTrip) {
  for (KernelPath p : available_kernel_paths()) {
    KernelPath q = KernelPath::Auto;
    ASSERT_TRUE(parse_kernel_path(kernel_path_name(p), &q));
    EXPECT_EQ(p, q);
  }
  KernelPath q;
  EXPECT_FALSE(parse_kernel_path("avx1024", &q));
  EXPECT_EQ(available_kernel_paths().front(), KernelPath::Scalar);
}

// The bounds of a sane model (lib/format/bounds.h): each field outside them is refused by name.
TEST(Format, BoundsOfASaneModel) {
  tools::ModelSpec s = small_spec();
  s.z_size = 4294967295u;  // x + z summed in 32 bits would wrap
  expect_error(load_spec(s), ErrorCode::InvalidModel, "z_size 4294967295 is above 65536");

  for (float fps : {1e-45f, 0.5f, 1e38f, std::numeric_limits<float>::quiet_NaN()}) {
    s = small_spec();
    s.fps = fps;
    expect_error(load_spec(s), ErrorCode::InvalidModel, "skeleton: fps is ");
  }

  s = small_spec();
  s.names.resize(4097, "j");
  s.parents.assign(4097, 0);
  s.parents[0] = -1;
  s.offsets.assign(std::size_t{4097} * 3, 0.0f);
  expect_error(load_spec(s), ErrorCode::InvalidModel, "skeleton: has 4097 joints, at most 4096");

  s = small_spec();
  for (int i = 0; i < 4097; ++i) s.x_segments.push_back({"extra" + std::to_string(i), 0, 0});
  expect_error(load_spec(s), ErrorCode::InvalidModel,
               "x layout: has " + std::to_string(4097 + small_spec().x_segments.size()) + " segments, at most 4096");

  s = small_spec();  // a hidden layer of 70,000: its int8 dot products could overflow int32
  tools::LayerSpec& wide = s.networks[0].layers[0];
  wide.outputs = 70000;
  wide.weight.rows = 70000;
  wide.weight.f32.assign(std::size_t(70000) * wide.inputs, 0.0f);
  wide.bias.assign(70000, 0.0f);
  expect_error(load_spec(s), ErrorCode::InvalidModel,
               "decompressor layer 1: has 30 inputs and 70000 outputs, at most 65536");

  s = small_spec();
  const tools::LayerSpec square = [] {
    tools::LayerSpec l;
    l.inputs = l.outputs = 16;
    l.activation = 1;
    l.weight.rows = l.weight.cols = 16;
    l.weight.f32.assign(256, 0.0f);
    l.bias.assign(16, 0.0f);
    return l;
  }();
  s.networks[0].layers.insert(s.networks[0].layers.begin() + 1, 64, square);
  expect_error(load_spec(s), ErrorCode::InvalidModel, "decompressor: has 66 layers, at most 64");
}
