// The scalar reference evaluator against numpy (float64) on models the trainer's writer wrote:
// the Python -> C++ round trip of the format, and the oracle that the kernels are tested against.
#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"

using namespace lmm;

TEST(Reference, MatchesNumpyOnTrainerWrittenModels) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  const std::vector<test::GoldenCase> cases = test::golden_cases();
  ASSERT_GE(cases.size(), 3u) << "no golden cases in " << test::golden_dir();
  for (const test::GoldenCase& c : cases) {
    if (c.name.rfind("torch_", 0) == 0) continue;  // PyTorch outputs: test_golden.cpp
    SCOPED_TRACE(c.name);
    NetworkRole role = NetworkRole::Decompressor;
    ASSERT_TRUE(test::role_named(c.role, &role)) << "unknown role " << c.role;
    auto model = Model::load_file(test::golden_dir() + "/" + c.name + ".lmm");
    ASSERT_TRUE(model.ok()) << model.status().message();
    const std::vector<float> in = test::read_floats(test::golden_dir() + "/" + c.name + ".in.f32");
    const std::vector<float> expected = test::read_floats(test::golden_dir() + "/" + c.name + ".out.f32");
    ASSERT_EQ(in.size(), c.rows * c.inputs);
    ASSERT_EQ(expected.size(), c.rows * c.outputs);
    std::vector<float> out(c.outputs);
    for (std::size_t r = 0; r < c.rows; ++r) {
      ASSERT_TRUE(reference_evaluate(*model, role, Span<const float>(in.data() + r * c.inputs, c.inputs), out).ok());
      for (std::size_t o = 0; o < c.outputs; ++o) {
        const float e = expected[r * c.outputs + o];
        ASSERT_NEAR(out[o], e, 1e-5 * std::max(1.0f, std::fabs(e))) << "row " << r << " output " << o;
      }
    }
  }
}

TEST(Reference, RejectsWrongSizesAndMissingNetworks) {
  auto m = test::load_spec(test::small_spec());
  ASSERT_TRUE(m.ok());
  std::vector<float> in(29), out(m->pose_size());
  Status s = reference_evaluate(*m, NetworkRole::Decompressor, in, out);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  in.resize(30);
  EXPECT_TRUE(reference_evaluate(*m, NetworkRole::Decompressor, in, out).ok());
  s = reference_evaluate(*m, NetworkRole::Stepper, in, out);
  EXPECT_EQ(s.code(), ErrorCode::MissingData);
  EXPECT_NE(s.message().find("has no stepper"), std::string::npos);
}
