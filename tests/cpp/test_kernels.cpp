// Every compiled kernel path on this machine against the reference evaluator, for layer shapes
// that are and are not multiples of the register widths, single pose and batch.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <random>
#include <string>

#include "test_util.h"

using namespace lmm;

namespace {

struct Shape {
  const char* name;
  std::vector<std::uint32_t> sizes;  // network sizes, first = inputs
  int hidden_activation;             // 1 ReLU, 2 ELU
  int role;                          // 0 compressor, 1 decompressor
};

// A model whose network of `role` has exactly the given sizes (the layouts adapt).
tools::ModelSpec spec_for(const Shape& s, unsigned seed) {
  std::mt19937 rng(seed);
  tools::ModelSpec spec = test::small_spec(seed, 4, 3, {8}, 0);
  spec.networks.clear();
  // Free-form layouts: one segment each, sized so the network fits its role.
  spec.x_segments = {{"features", 0, 0}};
  spec.y_segments = {{"pose", 0, 0}};
  if (s.role == 1) {
    spec.z_size = 1;
    spec.x_size = s.sizes.front() - 1;
    spec.y_size = s.sizes.back();
  } else {
    spec.y_size = s.sizes.front();
    spec.x_size = 5;
    spec.z_size = s.sizes.back();
  }
  spec.x_segments[0].size = spec.x_size;
  spec.y_segments[0].size = spec.y_size;
  spec.networks.push_back(test::random_network(rng, s.role, s.sizes, s.hidden_activation));
  return spec;
}

const Shape kShapes[] = {
    {"reference_59_512_338", {59, 512, 338}, 1, 1},
    {"odd_30_37_19_53", {30, 37, 19, 53}, 1, 1},
    {"tiny_2_1_1", {2, 1, 1}, 1, 1},
    {"wide_input_700_33_17", {700, 33, 17}, 1, 1},
    {"elu_compressor_96_48_48_7", {96, 48, 48, 7}, 2, 0},
    {"exact_panels_32_64_16", {32, 64, 16}, 1, 1},
    {"single_layer_13_5", {13, 5}, 1, 1},
};

NetworkRole role_of(int r) { return r == 0 ? NetworkRole::Compressor : NetworkRole::Decompressor; }

double tolerance(float ref) { return 1e-5 * std::max(1.0, double(std::fabs(ref))); }

}  // namespace

TEST(Kernels, EveryPathMatchesTheReferenceSinglePose) {
  const std::vector<KernelPath> paths = available_kernel_paths();
  ASSERT_FALSE(paths.empty());
  for (const Shape& shape : kShapes) {
    const tools::ModelSpec spec = spec_for(shape, 17);
    for (KernelPath path : paths) {
      for (bool skip : {true, false}) {
        SCOPED_TRACE(std::string(shape.name) + " on " + kernel_path_name(path) +
                     (skip ? " (skipping zeros)" : " (dense)"));
        LoadOptions o;
        o.kernel_path = path;
        o.skip_zero_inputs = skip;
        auto m = test::load_spec(spec, o);
        ASSERT_TRUE(m.ok()) << m.status().message();
        ASSERT_EQ(m->kernel_path(), path);
        Workspace ws(*m);
        std::mt19937 rng(5);
        const NetworkRole role = role_of(shape.role);
        const std::uint32_t in = shape.sizes.front(), out = shape.sizes.back();
        std::vector<float> x, y(out), ref(out);
        for (int trial = 0; trial < 6; ++trial) {
          x = test::random_floats(rng, in, -2.0f, 2.0f);
          if (trial == 5)
            for (std::size_t i = 0; i < x.size(); i += 3) x[i] = 0.0f;  // zero inputs, mean-valued features
          ASSERT_TRUE(evaluate_network(*m, role, x, ws, y).ok());
          ASSERT_TRUE(reference_evaluate(*m, role, x, ref).ok());
          for (std::uint32_t o2 = 0; o2 < out; ++o2) ASSERT_NEAR(y[o2], ref[o2], tolerance(ref[o2])) << "output " << o2;
        }
      }
    }
  }
}

TEST(Kernels, BatchMatchesSinglePoseOnEveryPath) {
  const Shape& shape = kShapes[1];
  const tools::ModelSpec spec = spec_for(shape, 23);
  const std::uint32_t xs = spec.x_size, zs = spec.z_size, ys = spec.y_size;
  for (KernelPath path : available_kernel_paths()) {
    SCOPED_TRACE(kernel_path_name(path));
    LoadOptions o;
    o.kernel_path = path;
    auto m = test::load_spec(spec, o);
    ASSERT_TRUE(m.ok());
    std::mt19937 rng(9);
    // Row counts around every tile height (3, 6, 12) and past the workspace's batch (chunking).
    for (std::size_t rows : {1u, 2u, 3u, 5u, 6u, 7u, 11u, 12u, 13u, 25u, 37u, 100u}) {
      Workspace ws(*m, 16);
      const std::vector<float> x = test::random_floats(rng, rows * xs, -2.0f, 2.0f);
      const std::vector<float> z = test::random_floats(rng, rows * zs, -2.0f, 2.0f);
      std::vector<float> y(rows * ys), single(ys), ref(ys);
      ASSERT_TRUE(decompress_batch(*m, rows, x, z, ws, y).ok());
      for (std::size_t r = 0; r < rows; ++r) {
        Span<const float> xr(x.data() + r * xs, xs), zr(z.data() + r * zs, zs);
        ASSERT_TRUE(decompress(*m, xr, zr, ws, single).ok());
        std::vector<float> in(xr.begin(), xr.end());
        in.insert(in.end(), zr.begin(), zr.end());
        ASSERT_TRUE(reference_evaluate(*m, NetworkRole::Decompressor, in, ref).ok());
        for (std::uint32_t k = 0; k < ys; ++k) {
          ASSERT_NEAR(y[r * ys + k], ref[k], tolerance(ref[k])) << rows << " rows, row " << r << ", output " << k;
          ASSERT_NEAR(single[k], ref[k], tolerance(ref[k]));
        }
      }
    }
  }
}

TEST(Kernels, ScalarIsAlwaysAvailableAndAutoPicksTheBest) {
  const std::vector<KernelPath> paths = available_kernel_paths();
  EXPECT_EQ(paths.front(), KernelPath::Scalar);
  if (std::getenv("LMM_ARCH") == nullptr) {
    EXPECT_EQ(default_kernel_path(), paths.back());
  }
#if defined(__x86_64__)
  EXPECT_TRUE(kernel_path_available(KernelPath::SSE2));
#endif
}

// The table of paths (lib/kernels/paths.def) gives every value from 1 up a name, with no gap and
// no name twice: each name, and each without its dots, parses back to its own value.
TEST(Kernels, EveryPathNameRoundTrips) {
  constexpr int kBeyondAnyPath = 64;
  int named = 0;
  for (int v = 1; v < kBeyondAnyPath; ++v) {
    const KernelPath path = static_cast<KernelPath>(v);
    const std::string name = kernel_path_name(path);
    if (name == "unknown") break;
    ++named;
    SCOPED_TRACE(name);
    KernelPath parsed = KernelPath::Auto;
    ASSERT_TRUE(parse_kernel_path(name, &parsed));
    EXPECT_EQ(parsed, path);
    std::string undotted, upper;
    for (char ch : name) {
      if (ch != '.') undotted.push_back(ch);
      upper.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(ch))));
    }
    parsed = KernelPath::Auto;
    ASSERT_TRUE(parse_kernel_path(undotted, &parsed));
    EXPECT_EQ(parsed, path);
    parsed = KernelPath::Auto;
    ASSERT_TRUE(parse_kernel_path(upper, &parsed));
    EXPECT_EQ(parsed, path);
  }
  EXPECT_GE(named, static_cast<int>(KernelPath::NEONDOT));
  for (int v = named + 1; v < kBeyondAnyPath; ++v)
    EXPECT_STREQ(kernel_path_name(static_cast<KernelPath>(v)), "unknown") << v;
  EXPECT_STREQ(kernel_path_name(KernelPath::Auto), "auto");
  for (KernelPath path : available_kernel_paths()) EXPECT_TRUE(kernel_path_available(path));
  EXPECT_FALSE(kernel_path_available(KernelPath::Auto));
}
