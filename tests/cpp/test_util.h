// Helpers shared by the C++ tests: random model specs and loading from bytes.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lmm/lmm.h"
#include "model_writer.h"

namespace lmm::test {

inline std::vector<float> random_floats(std::mt19937& rng, std::size_t n, float lo = -1.0f, float hi = 1.0f) {
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (float& f : v) f = d(rng);
  return v;
}

inline tools::LayerSpec random_layer(std::mt19937& rng, std::uint32_t inputs, std::uint32_t outputs, int activation) {
  tools::LayerSpec l;
  l.inputs = inputs;
  l.outputs = outputs;
  l.activation = activation;
  l.weight.rows = outputs;
  l.weight.cols = inputs;
  const float a = 1.7f / std::sqrt(static_cast<float>(inputs));
  l.weight.f32 = random_floats(rng, std::size_t(inputs) * outputs, -a, a);
  l.bias = random_floats(rng, outputs, -0.1f, 0.1f);
  return l;
}

// A network through the given sizes: hidden layers use `hidden_activation`, the last none.
inline tools::NetworkSpec random_network(std::mt19937& rng, int role, const std::vector<std::uint32_t>& sizes,
                                         int hidden_activation = 1) {
  tools::NetworkSpec n;
  n.role = role;
  for (std::size_t i = 0; i + 1 < sizes.size(); ++i)
    n.layers.push_back(random_layer(rng, sizes[i], sizes[i + 1], i + 2 < sizes.size() ? hidden_activation : 0));
  n.input_mean = random_floats(rng, sizes.front(), -0.5f, 0.5f);
  n.input_std = random_floats(rng, sizes.front(), 0.5f, 2.0f);
  n.output_mean = random_floats(rng, sizes.back(), -0.5f, 0.5f);
  n.output_std = random_floats(rng, sizes.back(), 0.5f, 2.0f);
  return n;
}

// A complete small model: a chain skeleton of `joints`, the standard layouts, a decompressor
// with the given hidden widths, and a database of `frames` frames.
inline tools::ModelSpec small_spec(unsigned seed = 1, std::uint32_t joints = 4, std::uint32_t z = 3,
                                   std::vector<std::uint32_t> hidden = {16}, std::uint32_t frames = 5) {
  std::mt19937 rng(seed);
  tools::ModelSpec s;
  s.producer = "lmm tests";
  s.metadata = {{"seed", std::to_string(seed)}};
  for (std::uint32_t j = 0; j < joints; ++j) {
    s.names.push_back(j == 0 ? "Simulation" : "joint" + std::to_string(j));
    s.parents.push_back(static_cast<std::int16_t>(static_cast<int>(j) - 1));
  }
  s.offsets = random_floats(rng, joints * 3, -0.2f, 0.2f);
  s.fps = 60.0f;
  s.source_fps = 30.0f;
  s.x_segments = tools::feature_segments(&s.x_size);
  s.y_segments = tools::pose_segments(joints, &s.y_size);
  s.z_size = z;
  std::vector<std::uint32_t> sizes{s.x_size + z};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(s.y_size);
  s.networks.push_back(random_network(rng, 1, sizes));
  if (frames > 0) {
    s.has_database = true;
    s.frames = frames;
    s.clips = {{"clip", 0, frames}};
    tools::TensorSpec x;
    x.rows = frames;
    x.cols = s.x_size;
    x.f32 = random_floats(rng, std::size_t(frames) * s.x_size);
    tools::TensorSpec zt;
    zt.rows = frames;
    zt.cols = z;
    zt.f32 = random_floats(rng, std::size_t(frames) * z);
    s.db_x = x;
    s.db_z = zt;
  }
  return s;
}

// Every network of `s` as int8: symmetric per-row int8 weights (one all-zero output channel
// where there are more than two) and fixed activation scales (signed first layer, then ReLU).
inline void quantise_spec(tools::ModelSpec& s, float in_scale = 0.03f, float hidden_scale = 0.02f) {
  for (tools::NetworkSpec& n : s.networks) {
    for (std::size_t l = 0; l < n.layers.size(); ++l) {
      tools::LayerSpec& layer = n.layers[l];
      tools::TensorSpec& w = layer.weight;
      w.scales.assign(w.rows, 1.0f);
      w.i8.assign(w.f32.size(), 0);
      for (std::uint32_t r = 0; r < w.rows; ++r) {
        float amax = 0.0f;
        for (std::uint32_t c = 0; c < w.cols; ++c) amax = std::max(amax, std::fabs(w.f32[r * w.cols + c]));
        const float scale = amax > 0 ? amax / 127.0f : 1.0f;
        w.scales[r] = scale;
        for (std::uint32_t c = 0; c < w.cols; ++c)
          w.i8[r * w.cols + c] = static_cast<std::int8_t>(std::lround(w.f32[r * w.cols + c] / scale));
      }
      if (w.rows > 2)  // one all-zero output channel
        for (std::uint32_t c = 0; c < w.cols; ++c) w.i8[w.cols + c] = 0;
      w.f32.clear();
      w.dtype = tools::SpecDType::I8;
      layer.quantised_input = true;
      layer.input_scale = l == 0 ? in_scale : hidden_scale;
      layer.input_qmin = l == 0 ? -127 : 0;
      layer.input_qmax = 127;
    }
  }
}

// The role network_role_name calls `name` (the golden index's role column); false when none.
inline bool role_named(const std::string& name, NetworkRole* role) {
  for (int r = 0; r < kNetworkRoleCount; ++r) {
    if (name == network_role_name(static_cast<NetworkRole>(r))) {
      *role = static_cast<NetworkRole>(r);
      return true;
    }
  }
  return false;
}

inline Result<Model> load_spec(const tools::ModelSpec& spec, LoadOptions options = {}) {
  const std::vector<std::uint8_t> bytes = tools::serialize(spec);
  return Model::load_memory(Span<const std::uint8_t>(bytes.data(), bytes.size()), options, "test.lmm");
}

// A model file loaded for one kernel path.
inline Result<Model> load_on_path(const std::string& path, KernelPath kernel_path) {
  LoadOptions o;
  o.kernel_path = kernel_path;
  return Model::load_file(path, o);
}

inline Result<Model> load_bytes(const std::vector<std::uint8_t>& bytes, LoadOptions options = {}) {
  return Model::load_memory(Span<const std::uint8_t>(bytes.data(), bytes.size()), options, "test.lmm");
}

// One case of the golden index (index.txt: name role rows inputs outputs).
struct GoldenCase {
  std::string name, role;
  std::size_t rows = 0, inputs = 0, outputs = 0;
};

// Directory of the trainer-written golden files (a ctest fixture writes it).
inline std::string golden_dir() {
  const char* d = std::getenv("LMM_GOLDEN_DIR");
  return d ? std::string(d) : std::string();
}

// The cases golden_dir()/index.txt lists.
inline std::vector<GoldenCase> golden_cases() {
  std::vector<GoldenCase> cases;
  std::ifstream index(golden_dir() + "/index.txt");
  std::string line;
  while (std::getline(index, line)) {
    std::istringstream s(line);
    GoldenCase c;
    if (s >> c.name >> c.role >> c.rows >> c.inputs >> c.outputs) cases.push_back(c);
  }
  return cases;
}

// A decoded joint's global transform against the trainer's forward kinematics (its 3 position and
// 4 rotation values, w first), within 2e-5; a rotation and its negation are the same rotation.
inline void expect_near_trainer_fk(const Vec3& position, Quat q, const float* want_position, const float* want_rotation,
                                   std::size_t frame, std::size_t joint) {
  EXPECT_NEAR(position.x, want_position[0], 2e-5f) << "frame " << frame << " joint " << joint;
  EXPECT_NEAR(position.y, want_position[1], 2e-5f) << "frame " << frame << " joint " << joint;
  EXPECT_NEAR(position.z, want_position[2], 2e-5f) << "frame " << frame << " joint " << joint;
  if (q.w < 0) q = Quat{-q.w, -q.x, -q.y, -q.z};
  EXPECT_NEAR(q.w, want_rotation[0], 2e-5f) << "frame " << frame << " joint " << joint;
  EXPECT_NEAR(q.x, want_rotation[1], 2e-5f) << "frame " << frame << " joint " << joint;
  EXPECT_NEAR(q.y, want_rotation[2], 2e-5f) << "frame " << frame << " joint " << joint;
  EXPECT_NEAR(q.z, want_rotation[3], 2e-5f) << "frame " << frame << " joint " << joint;
}

inline std::vector<float> read_floats(const std::string& path) {
  std::vector<float> v;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::fseek(f, 0, SEEK_END);
    const long n = std::ftell(f);
    std::fseek(f, 0, SEEK_SET);
    v.resize(static_cast<std::size_t>(n) / sizeof(float));
    if (std::fread(v.data(), sizeof(float), v.size(), f) != v.size()) v.clear();
    std::fclose(f);
  }
  return v;
}

}  // namespace lmm::test
