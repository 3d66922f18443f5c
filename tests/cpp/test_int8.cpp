// int8 networks: every path bit-identical to the reference's integer arithmetic and to the
// trainer's emulation of it; bad int8 data refused at load.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "test_util.h"

using namespace lmm;

namespace {

tools::ModelSpec int8_spec(unsigned seed, const std::vector<std::uint32_t>& hidden, std::uint32_t z) {
  tools::ModelSpec s = test::small_spec(seed, 6, z, hidden, 8);
  test::quantise_spec(s);
  return s;
}

std::vector<float> random_inputs(std::mt19937& rng, std::size_t n) {
  std::vector<float> v = test::random_floats(rng, n, -4.0f, 4.0f);
  for (std::size_t i = 0; i < n; i += 7) v[i] *= 30.0f;  // beyond the clamps
  return v;
}

// Row r of the batch (x, z): the reference's output and a single-pose decompress of it.
bool reference_and_single(const Model& m, const std::vector<float>& x, const std::vector<float>& z, std::size_t r,
                          Workspace& ws, std::vector<float>& ref, std::vector<float>& single) {
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  std::vector<float> in(x.begin() + static_cast<std::ptrdiff_t>(r * xs),
                        x.begin() + static_cast<std::ptrdiff_t>((r + 1) * xs));
  in.insert(in.end(), z.begin() + static_cast<std::ptrdiff_t>(r * zs),
            z.begin() + static_cast<std::ptrdiff_t>((r + 1) * zs));
  return reference_evaluate(m, NetworkRole::Decompressor, in, ref).ok() &&
         decompress(m, Span<const float>(in.data(), xs), Span<const float>(in.data() + xs, zs), ws, single).ok();
}

}  // namespace

TEST(Int8, EveryPathIsBitIdenticalToTheReference) {
  const std::vector<std::vector<std::uint32_t>> shapes = {{512}, {37, 19}, {3}, {64, 64}, {100}};
  for (std::size_t si = 0; si < shapes.size(); ++si) {
    const tools::ModelSpec spec = int8_spec(31 + static_cast<unsigned>(si), shapes[si], si == 2 ? 1 : 5);
    for (KernelPath path : available_kernel_paths()) {
      for (bool skip : {true, false}) {
        SCOPED_TRACE("shape " + std::to_string(si) + " on " + kernel_path_name(path) + (skip ? "" : " (dense)"));
        LoadOptions o;
        o.kernel_path = path;
        o.skip_zero_inputs = skip;
        auto m = test::load_spec(spec, o);
        ASSERT_TRUE(m.ok()) << m.status().message();
        ASSERT_EQ(m->network(NetworkRole::Decompressor)->layers[0].dtype, DType::I8);
        const std::size_t xs = m->feature_size(), zs = m->latent_size(), ys = m->pose_size();
        std::mt19937 rng(3);
        for (std::size_t rows : {1u, 3u, 4u, 5u, 9u, 17u}) {
          const std::vector<float> x = random_inputs(rng, rows * xs), z = random_inputs(rng, rows * zs);
          Workspace ws(*m, 8);
          std::vector<float> y(rows * ys), single(ys), ref(ys);
          ASSERT_TRUE(decompress_batch(*m, rows, x, z, ws, y).ok());
          for (std::size_t r = 0; r < rows; ++r) {
            ASSERT_TRUE(reference_and_single(*m, x, z, r, ws, ref, single));
            for (std::size_t k = 0; k < ys; ++k) {
              ASSERT_EQ(single[k], ref[k]) << "row " << r << " output " << k;
              ASSERT_EQ(y[r * ys + k], ref[k]) << rows << " rows, row " << r << " output " << k;
            }
          }
        }
      }
    }
  }
}

// Every int8 golden case, whatever its role: each row through evaluate_network (the single-row
// kernels), and all rows at once through the role's batch call.
TEST(Int8, RuntimeMatchesTheTrainersEmulationBitForBit) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  int cases = 0;
  std::ifstream index(test::golden_dir() + "/index.txt");
  std::string line;
  while (std::getline(index, line)) {
    std::istringstream ls(line);
    std::string name, role_name;
    std::size_t rows = 0, inputs = 0, outputs = 0;
    if (!(ls >> name >> role_name >> rows >> inputs >> outputs) || name.rfind("int8_", 0) != 0) continue;
    ++cases;
    NetworkRole role = NetworkRole::Decompressor;
    ASSERT_TRUE(test::role_named(role_name, &role)) << name << ": unknown role " << role_name;
    const std::string base = test::golden_dir() + "/" + name;
    const std::vector<float> in = test::read_floats(base + ".in.f32"), expected = test::read_floats(base + ".out.f32");
    ASSERT_EQ(in.size(), rows * inputs);
    ASSERT_EQ(expected.size(), rows * outputs);
    for (KernelPath path : available_kernel_paths()) {
      SCOPED_TRACE(name + " on " + kernel_path_name(path));
      LoadOptions o;
      o.kernel_path = path;
      auto m = Model::load_file(base + ".lmm", o);
      ASSERT_TRUE(m.ok()) << m.status().message();
      Workspace ws(*m, rows);
      std::vector<float> single(outputs);
      for (std::size_t r = 0; r < rows; ++r) {
        ASSERT_TRUE(evaluate_network(*m, role, Span<const float>(in.data() + r * inputs, inputs), ws, single).ok());
        EXPECT_EQ(std::memcmp(single.data(), expected.data() + r * outputs, outputs * sizeof(float)), 0) << "row " << r;
      }
      const std::size_t xs = m->feature_size(), zs = m->latent_size();
      // The role's batch call, and what it gives as `expected` says it: rows of `got`.
      std::vector<float> got(rows * outputs), want = expected;
      switch (role) {
        case NetworkRole::Decompressor:
        case NetworkRole::Stepper: {
          ASSERT_EQ(xs + zs, inputs);
          std::vector<float> x, z;
          for (std::size_t r = 0; r < rows; ++r) {
            x.insert(x.end(), in.begin() + static_cast<std::ptrdiff_t>(r * inputs),
                     in.begin() + static_cast<std::ptrdiff_t>(r * inputs + xs));
            z.insert(z.end(), in.begin() + static_cast<std::ptrdiff_t>(r * inputs + xs),
                     in.begin() + static_cast<std::ptrdiff_t>((r + 1) * inputs));
          }
          if (role == NetworkRole::Decompressor) {
            ASSERT_TRUE(decompress_batch(*m, rows, x, z, ws, got).ok());
            break;
          }
          // The stepper's outputs are deltas: step_batch gives x + dx and z + dz.
          std::vector<float> xn(rows * xs), zn(rows * zs);
          ASSERT_TRUE(step_batch(*m, rows, x, z, ws, xn, zn).ok());
          for (std::size_t r = 0; r < rows; ++r) {
            for (std::size_t k = 0; k < xs + zs; ++k) {
              got[r * outputs + k] = k < xs ? xn[r * xs + k] : zn[r * zs + k - xs];
              want[r * outputs + k] += in[r * inputs + k];
            }
          }
          break;
        }
        case NetworkRole::Projector: {
          ASSERT_EQ(xs, inputs);
          std::vector<float> xo(rows * xs), zo(rows * zs);
          ASSERT_TRUE(project_batch(*m, rows, in, ws, xo, zo).ok());
          for (std::size_t r = 0; r < rows; ++r)
            for (std::size_t k = 0; k < xs + zs; ++k)
              got[r * outputs + k] = k < xs ? xo[r * xs + k] : zo[r * zs + k - xs];
          break;
        }
        case NetworkRole::Compressor: continue;  // no batch call: evaluate_network above is its API
      }
      EXPECT_EQ(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)), 0) << "batch differs";
    }
  }
  EXPECT_GE(cases, 2);
}

TEST(Int8, BadInt8DataIsRefused) {
  auto expect = [](const tools::ModelSpec& s, const std::string& fragment) {
    auto r = test::load_spec(s);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidModel);
    EXPECT_NE(r.status().message().find(fragment), std::string::npos) << r.status().message();
  };
  tools::ModelSpec s = int8_spec(5, {16}, 3);
  ASSERT_TRUE(test::load_spec(s).ok());
  tools::ModelSpec t = s;
  t.networks[0].layers[1].weight.scales[2] = std::numeric_limits<float>::quiet_NaN();
  expect(t, "decompressor layer 2: weights: scale 2 is nan");
  t = s;
  t.networks[0].layers[1].weight.scales[0] = 0.0f;
  expect(t, "decompressor layer 2: weights: scale 0 is 0");
  t = s;
  t.networks[0].layers[0].weight.i8.pop_back();
  expect(t, "decompressor layer 1: weights have 479 values, expected 480");
  t = s;
  t.networks[0].layers[0].weight.i8[5] = -128;
  expect(t, "value 5 is -128");
  t = s;
  t.networks[0].layers[1].input_qmax = 200;
  expect(t, "input activation range [0, 200] is not inside [-127, 127]");
  t = s;
  t.networks[0].layers[0].input_scale = std::numeric_limits<float>::infinity();
  expect(t, "input activation scale is inf");
  t = s;
  t.networks[0].layers[1].weight.scales.pop_back();
  expect(t, "has 82 scales, expected 83");
  // A float32 layer among int8 ones takes float activations: an input scale there is refused.
  t = s;
  tools::LayerSpec& l = t.networks[0].layers[1];
  l.weight.dtype = tools::SpecDType::F32;
  l.weight.f32.assign(l.weight.i8.size(), 0.5f);
  l.weight.i8.clear();
  l.weight.scales.clear();
  expect(t, "decompressor layer 2: float32 weights take no input activation scale");
  l.quantised_input = false;
  ASSERT_TRUE(test::load_spec(t).ok());
}

// A float32 first layer before int8 ones (the trainer's default int8 export): every path computes
// the reference's function. The float layer's sums round differently per path (FMA order, no FMA
// on SSE), which can move an input of the next int8 layer by one step, so this is a tolerance
// test, with most outputs still bit-identical.
TEST(Int8, FloatFirstLayerBeforeInt8LayersMatchesTheReferenceOnEveryPath) {
  const std::vector<std::vector<std::uint32_t>> shapes = {{512}, {37, 19}, {64, 64}};
  for (std::size_t si = 0; si < shapes.size(); ++si) {
    tools::ModelSpec spec = test::small_spec(71 + static_cast<unsigned>(si), 6, 5, shapes[si], 8);
    const tools::LayerSpec first = spec.networks[0].layers[0];
    test::quantise_spec(spec);
    spec.networks[0].layers[0] = first;
    for (KernelPath path : available_kernel_paths()) {
      SCOPED_TRACE("shape " + std::to_string(si) + " on " + kernel_path_name(path));
      LoadOptions o;
      o.kernel_path = path;
      auto m = test::load_spec(spec, o);
      ASSERT_TRUE(m.ok()) << m.status().message();
      const NetworkInfo* net = m->network(NetworkRole::Decompressor);
      ASSERT_EQ(net->layers[0].dtype, DType::F32);
      ASSERT_TRUE(net->has_int8_layers());
      const std::size_t xs = m->feature_size(), zs = m->latent_size(), ys = m->pose_size();
      std::mt19937 rng(5);
      std::size_t equal = 0, total = 0;
      for (std::size_t rows : {1u, 4u, 9u}) {
        const std::vector<float> x = random_inputs(rng, rows * xs), z = random_inputs(rng, rows * zs);
        Workspace ws(*m, 16);
        std::vector<float> y(rows * ys), single(ys), ref(ys);
        ASSERT_TRUE(decompress_batch(*m, rows, x, z, ws, y).ok());
        for (std::size_t r = 0; r < rows; ++r) {
          ASSERT_TRUE(reference_and_single(*m, x, z, r, ws, ref, single));
          for (std::size_t k = 0; k < ys; ++k) {
            ASSERT_NEAR(single[k], ref[k], 0.02f * (1.0f + std::fabs(ref[k]))) << "row " << r << " output " << k;
            ASSERT_NEAR(y[r * ys + k], ref[k], 0.02f * (1.0f + std::fabs(ref[k]))) << rows << " rows, row " << r;
            equal += single[k] == ref[k];
            ++total;
          }
        }
      }
      EXPECT_GE(equal * 10, total * 9) << equal << " of " << total << " outputs bit-identical";
    }
  }
}
