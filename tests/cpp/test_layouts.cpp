// The x and y layouts exist once, in schemas/layouts.json: the trainer reads it in Python, the
// build turns it into lmm_layouts.h for C++. Every golden case's layouts, as the trainer laid them
// out (golden/layouts.txt) and as the runtime loads them from its .lmm, must equal what the C++
// table gives for that skeleton.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

using namespace lmm;

namespace {

using Segments = std::vector<tools::SegmentSpec>;

// case -> {"x" or "y" -> segments in order}, from lines "case x|y name offset size".
std::map<std::string, std::map<std::string, Segments>> read_golden_layouts(const std::string& path) {
  std::map<std::string, std::map<std::string, Segments>> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string name, vector, segment;
    std::uint32_t offset = 0, size = 0;
    if (fields >> name >> vector >> segment >> offset >> size)
      out[name][vector].push_back(tools::SegmentSpec{segment, offset, size});
  }
  return out;
}

void expect_same(const Segments& got, const Segments& want, const std::string& where) {
  ASSERT_EQ(got.size(), want.size()) << where;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].name, want[i].name) << where << " segment " << i;
    EXPECT_EQ(got[i].offset, want[i].offset) << where << " " << want[i].name;
    EXPECT_EQ(got[i].size, want[i].size) << where << " " << want[i].name;
  }
}

Segments loaded(const Layout& layout) {
  Segments out;
  for (const Segment& s : layout.segments) out.push_back(tools::SegmentSpec{s.name, s.offset, s.size});
  return out;
}

}  // namespace

TEST(Layouts, TrainerRuntimeAndTableAgreeOnEveryGoldenCase) {
  ASSERT_FALSE(test::golden_dir().empty()) << "LMM_GOLDEN_DIR is not set (ctest's golden fixture sets it)";
  const auto cases = read_golden_layouts(test::golden_dir() + "/layouts.txt");
  ASSERT_FALSE(cases.empty()) << "no layouts in golden/layouts.txt";
  std::size_t models = 0;
  std::uint32_t size = 0;
  const Segments x_table = tools::feature_segments(&size);
  for (const auto& [name, vectors] : cases) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(vectors.count("x") && vectors.count("y"));
    const Segments& y = vectors.at("y");
    std::uint32_t joints = 0;  // from the local positions: 3 values per stored joint
    for (const tools::SegmentSpec& s : y)
      if (s.name == "local_position") joints = 1 + s.size / 3;
    ASSERT_GT(joints, 1u) << "no local_position segment";
    const Segments y_table = tools::pose_segments(joints, &size);
    expect_same(vectors.at("x"), x_table, name + " x (trainer)");
    expect_same(y, y_table, name + " y (trainer)");
    std::ifstream probe(test::golden_dir() + "/" + name + ".lmm");
    if (!probe) continue;  // a case without a model file (forward kinematics only)
    auto m = Model::load_file(test::golden_dir() + "/" + name + ".lmm");
    ASSERT_TRUE(m.ok()) << m.status().message();
    ++models;
    EXPECT_EQ(m->skeleton().joint_count(), joints);
    expect_same(loaded(m->x_layout()), x_table, name + " x (runtime)");
    expect_same(loaded(m->y_layout()), y_table, name + " y (runtime)");
  }
  EXPECT_GE(models, 5u) << "the golden cases' model files were not found";
}
