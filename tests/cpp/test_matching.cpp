// The Stepper and the Projector (lmm/matching.h): on every kernel path they compute the
// reference evaluator's function (float layers within a tolerance, int8 layers bit for bit), the
// stepper adds its per-frame delta exactly, in place as well, batches agree with single rows,
// nothing allocates, and misuse and mis-sized networks are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "test_util.h"

// Counting allocator hook (alloc_hook.cpp): every operator new in this process counts.
std::size_t lmm_test_allocations() noexcept;

using namespace lmm;

namespace {

constexpr int kStepperRole = 2, kProjectorRole = 3;

// A small model (6 joints, latent z) with a decompressor and, after it, a stepper (x + z -> dx +
// dz) and a projector (x -> x + z) through the given hidden widths.
tools::ModelSpec matching_spec(unsigned seed, std::uint32_t z, const std::vector<std::uint32_t>& stepper_hidden,
                               const std::vector<std::uint32_t>& projector_hidden) {
  tools::ModelSpec s = test::small_spec(seed, 6, z, {16}, 8);
  std::mt19937 rng(seed + 1000);
  const std::uint32_t xs = s.x_size;
  std::vector<std::uint32_t> sizes{xs + z};
  sizes.insert(sizes.end(), stepper_hidden.begin(), stepper_hidden.end());
  sizes.push_back(xs + z);
  s.networks.push_back(test::random_network(rng, kStepperRole, sizes));
  sizes = {xs};
  sizes.insert(sizes.end(), projector_hidden.begin(), projector_hidden.end());
  sizes.push_back(xs + z);
  s.networks.push_back(test::random_network(rng, kProjectorRole, sizes));
  return s;
}

const std::vector<std::vector<std::uint32_t>> kHidden = {{512}, {37, 19}, {3}, {64, 64}};

std::vector<float> random_inputs(std::mt19937& rng, std::size_t n) {
  std::vector<float> v = test::random_floats(rng, n, -4.0f, 4.0f);
  for (std::size_t i = 0; i < n; i += 7) v[i] *= 30.0f;  // beyond the int8 clamps
  return v;
}

// Row r of a rows x n matrix.
std::vector<float> row(const std::vector<float>& v, std::size_t r, std::size_t n) {
  return {v.begin() + static_cast<std::ptrdiff_t>(r * n), v.begin() + static_cast<std::ptrdiff_t>((r + 1) * n)};
}

std::vector<float> concat(std::vector<float> a, const std::vector<float>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

double tolerance(double ref) { return 2e-5 * std::max(1.0, std::fabs(ref)); }

// step_batch and project_batch of `rows` random rows against the reference evaluator (for the
// stepper: x plus the reference's delta, summed in float as the runtime sums them), and every
// row again through step and project. exact: int8 networks, compared bit for bit, on inputs
// that reach past the clamps; otherwise float networks within a tolerance.
void check_against_reference(const Model& m, std::size_t rows, std::mt19937& rng, bool exact) {
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  Workspace ws(m, 8);  // fewer rows than some batches: the calls go 8 rows at a time
  auto inputs = [&](std::size_t n) { return exact ? random_inputs(rng, n) : test::random_floats(rng, n, -2.0f, 2.0f); };
  const std::vector<float> x = inputs(rows * xs), z = inputs(rows * zs);
  std::vector<float> xn(rows * xs), zn(rows * zs), xo(rows * xs), zo(rows * zs);
  ASSERT_TRUE(step_batch(m, rows, x, z, ws, xn, zn).ok());
  ASSERT_TRUE(project_batch(m, rows, x, ws, xo, zo).ok());
  std::vector<float> delta(xs + zs), proj(xs + zs), sx(xs), sz(zs), px(xs), pz(zs);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::vector<float> xr = row(x, r, xs), zr = row(z, r, zs), in = concat(xr, zr);
    ASSERT_TRUE(reference_evaluate(m, NetworkRole::Stepper, in, delta).ok());
    ASSERT_TRUE(reference_evaluate(m, NetworkRole::Projector, xr, proj).ok());
    ASSERT_TRUE(step(m, xr, zr, ws, sx, sz).ok());
    ASSERT_TRUE(project(m, xr, ws, px, pz).ok());
    const std::vector<float> stepped[] = {concat(row(xn, r, xs), row(zn, r, zs)), concat(sx, sz)};
    const std::vector<float> projected[] = {concat(row(xo, r, xs), row(zo, r, zs)), concat(px, pz)};
    for (int call = 0; call < 2; ++call) {
      SCOPED_TRACE(std::string(call == 0 ? "batch of " : "single row of ") + std::to_string(rows) + ", row " +
                   std::to_string(r));
      for (std::size_t k = 0; k < xs + zs; ++k) {
        const float want = in[k] + delta[k];
        if (exact) {
          ASSERT_EQ(stepped[call][k], want) << "stepper output " << k;
          ASSERT_EQ(projected[call][k], proj[k]) << "projector output " << k;
        } else {
          ASSERT_NEAR(stepped[call][k], double(in[k]) + double(delta[k]), tolerance(delta[k]) + tolerance(want))
              << "stepper output " << k;
          ASSERT_NEAR(projected[call][k], proj[k], tolerance(proj[k])) << "projector output " << k;
        }
      }
    }
  }
}

Result<Model> load_on(const tools::ModelSpec& spec, KernelPath path, bool skip = true) {
  LoadOptions o;
  o.kernel_path = path;
  o.skip_zero_inputs = skip;
  return test::load_spec(spec, o);
}

}  // namespace

TEST(Matching, FloatNetworksMatchTheReferenceOnEveryPath) {
  for (std::size_t si = 0; si < kHidden.size(); ++si) {
    const tools::ModelSpec spec =
        matching_spec(41 + static_cast<unsigned>(si), si == 2 ? 1 : 5, kHidden[si], kHidden[(si + 1) % kHidden.size()]);
    for (KernelPath path : available_kernel_paths()) {
      for (bool skip : {true, false}) {
        SCOPED_TRACE("shape " + std::to_string(si) + " on " + kernel_path_name(path) + (skip ? "" : " (dense)"));
        auto m = load_on(spec, path, skip);
        ASSERT_TRUE(m.ok()) << m.status().message();
        ASSERT_FALSE(m->network(NetworkRole::Stepper)->has_int8_layers());
        std::mt19937 rng(7);
        for (std::size_t rows : {1u, 3u, 4u, 9u, 17u}) check_against_reference(*m, rows, rng, false);
      }
    }
  }
}

TEST(Matching, Int8NetworksAreBitIdenticalToTheReferenceOnEveryPath) {
  for (std::size_t si = 0; si < kHidden.size(); ++si) {
    tools::ModelSpec spec =
        matching_spec(51 + static_cast<unsigned>(si), si == 2 ? 1 : 5, kHidden[si], kHidden[(si + 1) % kHidden.size()]);
    test::quantise_spec(spec);
    for (KernelPath path : available_kernel_paths()) {
      for (bool skip : {true, false}) {
        SCOPED_TRACE("shape " + std::to_string(si) + " on " + kernel_path_name(path) + (skip ? "" : " (dense)"));
        auto m = load_on(spec, path, skip);
        ASSERT_TRUE(m.ok()) << m.status().message();
        ASSERT_EQ(m->network(NetworkRole::Stepper)->layers[0].dtype, DType::I8);
        ASSERT_EQ(m->network(NetworkRole::Projector)->layers[0].dtype, DType::I8);
        std::mt19937 rng(9);
        for (std::size_t rows : {1u, 3u, 4u, 9u, 17u}) check_against_reference(*m, rows, rng, true);
      }
    }
  }
}

// x_next = x + dx exactly, dx being the stepper network's own output (evaluate_network).
TEST(Matching, StepAddsTheNetworksDeltaExactly) {
  const tools::ModelSpec spec = matching_spec(61, 5, {64}, {32});
  for (KernelPath path : available_kernel_paths()) {
    SCOPED_TRACE(kernel_path_name(path));
    auto m = load_on(spec, path);
    ASSERT_TRUE(m.ok()) << m.status().message();
    const std::size_t xs = m->feature_size(), zs = m->latent_size();
    Workspace ws(*m);
    std::mt19937 rng(3);
    std::vector<float> delta(xs + zs), xn(xs), zn(zs), proj(xs + zs), xo(xs), zo(zs);
    for (int trial = 0; trial < 8; ++trial) {
      const std::vector<float> x = random_inputs(rng, xs), z = random_inputs(rng, zs);
      ASSERT_TRUE(evaluate_network(*m, NetworkRole::Stepper, concat(x, z), ws, delta).ok());
      ASSERT_TRUE(step(*m, x, z, ws, xn, zn).ok());
      for (std::size_t i = 0; i < xs; ++i) ASSERT_EQ(xn[i], x[i] + delta[i]) << "x " << i;
      for (std::size_t j = 0; j < zs; ++j) ASSERT_EQ(zn[j], z[j] + delta[xs + j]) << "z " << j;
      ASSERT_TRUE(evaluate_network(*m, NetworkRole::Projector, x, ws, proj).ok());
      ASSERT_TRUE(project(*m, x, ws, xo, zo).ok());
      EXPECT_EQ(concat(xo, zo), proj);
    }
  }
}

TEST(Matching, InPlaceStepAndProjectGiveTheSameResults) {
  for (bool int8 : {false, true}) {
    tools::ModelSpec spec = matching_spec(71, 5, {48}, {40});
    if (int8) test::quantise_spec(spec);
    for (KernelPath path : available_kernel_paths()) {
      SCOPED_TRACE(std::string(kernel_path_name(path)) + (int8 ? " int8" : " float"));
      auto m = load_on(spec, path);
      ASSERT_TRUE(m.ok()) << m.status().message();
      const std::size_t xs = m->feature_size(), zs = m->latent_size();
      std::mt19937 rng(11);
      for (std::size_t rows : {1u, 5u, 19u}) {
        Workspace ws(*m, 4);  // several chunks: each reads its rows before writing them
        const std::vector<float> x0 = random_inputs(rng, rows * xs), z0 = random_inputs(rng, rows * zs);
        std::vector<float> xn(rows * xs), zn(rows * zs), xo(rows * xs), zo(rows * zs);
        ASSERT_TRUE(step_batch(*m, rows, x0, z0, ws, xn, zn).ok());
        ASSERT_TRUE(project_batch(*m, rows, x0, ws, xo, zo).ok());
        std::vector<float> x = x0, z = z0;
        ASSERT_TRUE(step_batch(*m, rows, x, z, ws, x, z).ok());
        EXPECT_EQ(x, xn) << rows << " rows";
        EXPECT_EQ(z, zn) << rows << " rows";
        std::vector<float> q = x0, zq(rows * zs);
        ASSERT_TRUE(project_batch(*m, rows, q, ws, q, zq).ok());
        EXPECT_EQ(q, xo) << rows << " rows";
        EXPECT_EQ(zq, zo) << rows << " rows";
        if (rows == 1) {  // and the single-row calls, stepping a character several frames
          x = x0;
          z = z0;
          std::vector<float> xs2 = x0, zs2 = z0, xt(xs), zt(zs);
          for (int frame = 0; frame < 4; ++frame) {
            ASSERT_TRUE(step(*m, x, z, ws, x, z).ok());
            ASSERT_TRUE(step(*m, xs2, zs2, ws, xt, zt).ok());
            xs2 = xt;
            zs2 = zt;
            ASSERT_EQ(x, xs2) << "frame " << frame;
            ASSERT_EQ(z, zs2) << "frame " << frame;
          }
          q = x0;
          ASSERT_TRUE(project(*m, q, ws, q, zq).ok());
          EXPECT_EQ(q, xo);
        }
      }
    }
  }
}

// The workspace has room for the widest network, whichever it is: here the stepper and the
// projector are much wider than the decompressor.
TEST(Matching, WorkspaceHasRoomForEveryNetwork) {
  const tools::ModelSpec spec = matching_spec(81, 5, {700}, {600, 20});
  auto m = test::load_spec(spec);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_LT(m->network(NetworkRole::Decompressor)->layers[0].outputs, 100u);
  std::mt19937 rng(2);
  check_against_reference(*m, 1, rng, false);
  check_against_reference(*m, 11, rng, false);
  // A workspace of a model with only the small decompressor is too small for them.
  auto small = test::load_spec(test::small_spec(81, 6, 5, {16}, 8));
  ASSERT_TRUE(small.ok());
  Workspace small_ws(*small);
  const std::size_t xs = m->feature_size(), zs = m->latent_size();
  std::vector<float> x(xs), z(zs), xn(xs), zn(zs);
  EXPECT_EQ(step(*m, x, z, small_ws, xn, zn).code(), ErrorCode::WorkspaceTooSmall);
  EXPECT_EQ(project(*m, x, small_ws, xn, zn).code(), ErrorCode::WorkspaceTooSmall);
}

TEST(Matching, NoAllocationInTheHotCalls) {
  auto m = test::load_spec(matching_spec(91, 32, {512}, {512}));
  ASSERT_TRUE(m.ok());
  constexpr std::size_t kRows = 8;
  const std::size_t xs = m->feature_size(), zs = m->latent_size();
  Workspace ws(*m, kRows);
  std::vector<float> x(kRows * xs, 0.5f), z(kRows * zs, 0.1f), xn(kRows * xs), zn(kRows * zs);
  const Span<float> x1(x.data(), xs), z1(z.data(), zs);
  ASSERT_TRUE(step(*m, x1, z1, ws, x1, z1).ok());  // warm up
  const std::size_t before = lmm_test_allocations();
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(step(*m, x1, z1, ws, x1, z1).ok());
    ASSERT_TRUE(step_batch(*m, kRows, x, z, ws, xn, zn).ok());
    ASSERT_TRUE(project(*m, Span<const float>(x.data(), xs), ws, Span<float>(xn.data(), xs), z1).ok());
    ASSERT_TRUE(project_batch(*m, kRows, x, ws, xn, zn).ok());
  }
  EXPECT_EQ(lmm_test_allocations(), before) << "the stepper and projector calls allocated";
}

TEST(Matching, BadCalls) {
  auto m = test::load_spec(matching_spec(5, 5, {32}, {32}));
  ASSERT_TRUE(m.ok()) << m.status().message();
  const std::size_t xs = m->feature_size(), zs = m->latent_size();
  Workspace ws(*m, 4);
  std::vector<float> x(xs, 0.0f), z(zs, 0.0f), xn(xs, -7.0f), zn(zs, -7.0f);
  auto untouched = [&] {
    for (float v : xn) ASSERT_EQ(v, -7.0f) << "nothing is written on error";
    for (float v : zn) ASSERT_EQ(v, -7.0f) << "nothing is written on error";
  };
  auto expect = [&](const Status& s, ErrorCode code, const std::string& fragment) {
    EXPECT_EQ(s.code(), code) << s.to_string();
    EXPECT_NE(s.message().find(fragment), std::string::npos) << s.message();
    untouched();
  };

  // Spans of the wrong size.
  std::vector<float> short_x(xs - 1), long_z(zs + 1), two_x(2 * xs), two_z(2 * zs);
  expect(step(*m, short_x, z, ws, xn, zn), ErrorCode::InvalidArgument, "x has 26 values, expected 27");
  expect(step(*m, x, long_z, ws, xn, zn), ErrorCode::InvalidArgument, "z has 6 values, expected 5");
  expect(step(*m, x, z, ws, short_x, zn), ErrorCode::InvalidArgument, "x_next has 26 values, expected 27");
  expect(step(*m, x, z, ws, xn, long_z), ErrorCode::InvalidArgument, "z_next has 6 values, expected 5");
  expect(step_batch(*m, 2, two_x, z, ws, xn, zn), ErrorCode::InvalidArgument, "z has 5 values, expected 10");
  expect(step_batch(*m, 2, two_x, two_z, ws, xn, zn), ErrorCode::InvalidArgument, "x_next has 27 values, expected 54");
  expect(project(*m, short_x, ws, xn, zn), ErrorCode::InvalidArgument, "query has 26 values, expected 27");
  expect(project(*m, x, ws, short_x, zn), ErrorCode::InvalidArgument, "x_out has 26 values, expected 27");
  expect(project(*m, x, ws, xn, long_z), ErrorCode::InvalidArgument, "z_out has 6 values, expected 5");
  expect(project_batch(*m, 2, two_x, ws, xn, zn), ErrorCode::InvalidArgument, "x_out has 27 values, expected 54");

  // NaN and infinite inputs.
  x[2] = std::numeric_limits<float>::quiet_NaN();
  expect(step(*m, x, z, ws, xn, zn), ErrorCode::InvalidArgument, "x[2] is not a finite number");
  expect(project(*m, x, ws, xn, zn), ErrorCode::InvalidArgument, "query[2] is not a finite number");
  x[2] = 0.0f;
  z[4] = -std::numeric_limits<float>::infinity();
  expect(step(*m, x, z, ws, xn, zn), ErrorCode::InvalidArgument, "z[4] is not a finite number");
  z[4] = 0.0f;

  // Workspaces that cannot run the networks.
  Workspace empty;
  expect(step(*m, x, z, empty, xn, zn), ErrorCode::WorkspaceTooSmall, "workspace");
  expect(project(*m, x, empty, xn, zn), ErrorCode::WorkspaceTooSmall, "workspace");

  // A model without a stepper or a projector.
  auto plain = test::load_spec(test::small_spec(5, 6, 5, {32}, 8));
  ASSERT_TRUE(plain.ok());
  expect(step(*plain, x, z, ws, xn, zn), ErrorCode::MissingData, "test.lmm: has no stepper");
  expect(step_batch(*plain, 1, x, z, ws, xn, zn), ErrorCode::MissingData, "has no stepper");
  expect(project(*plain, x, ws, xn, zn), ErrorCode::MissingData, "test.lmm: has no projector");
  expect(project_batch(*plain, 1, x, ws, xn, zn), ErrorCode::MissingData, "has no projector");

  // And the good calls do write.
  ASSERT_TRUE(step(*m, x, z, ws, xn, zn).ok());
  EXPECT_NE(xn[0], -7.0f);
}

// The validator holds the networks to the contract: the stepper maps x + z to dx + dz, the
// projector x to x + z.
TEST(Matching, MisSizedNetworksAreRefusedAtLoad) {
  const tools::ModelSpec good = matching_spec(7, 5, {16}, {16});
  ASSERT_TRUE(test::load_spec(good).ok());
  std::mt19937 rng(1);
  const std::uint32_t xs = good.x_size, zs = good.z_size;
  auto refused = [&](std::size_t index, const std::vector<std::uint32_t>& sizes, const std::string& message) {
    tools::ModelSpec s = good;
    s.networks[index] = test::random_network(rng, s.networks[index].role, sizes);
    auto r = test::load_spec(s);
    ASSERT_FALSE(r.ok()) << message;
    EXPECT_EQ(r.status().code(), ErrorCode::InvalidModel);
    EXPECT_EQ(r.status().message(), message);
  };
  refused(1, {xs + zs + 1, 16, xs + zs}, "test.lmm: stepper: has 33 inputs, expected 32 (features + latent)");
  refused(1, {xs, 16, xs + zs}, "test.lmm: stepper: has 27 inputs, expected 32 (features + latent)");
  refused(1, {xs + zs, 16, xs}, "test.lmm: stepper: has 27 outputs, expected 32 (features + latent)");
  refused(2, {xs + zs, 16, xs + zs}, "test.lmm: projector: has 32 inputs, expected 27 (features)");
  refused(2, {xs, 16, xs}, "test.lmm: projector: has 27 outputs, expected 32 (features + latent)");
  refused(2, {xs, 16, xs + zs + 3}, "test.lmm: projector: has 35 outputs, expected 32 (features + latent)");
}
