// Writing .lmm files from C++ (lmm import-holden, and tests that need hand-made or tampered
// models). The trainer's writer is train/lmm_train/lmmfile.py; both follow schemas/lmm.fbs.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lmm/status.h"

namespace lmm::tools {

enum class SpecDType : std::int8_t { F32 = 0, F16 = 1, I8 = 2, I4 = 3 };

struct TensorSpec {
  SpecDType dtype = SpecDType::F32;
  std::uint32_t rows = 0, cols = 0;
  std::vector<float> f32;
  std::vector<std::uint16_t> f16;
  std::vector<std::int8_t> i8;
  bool scales_per_row = true;
  std::vector<float> scales, offsets;
};

struct LayerSpec {
  std::uint32_t inputs = 0, outputs = 0;
  int activation = 0;  // 0 none, 1 ReLU, 2 ELU
  TensorSpec weight;
  std::vector<float> bias;
  bool quantised_input = false;
  float input_scale = 0.0f;
  int input_qmin = 0, input_qmax = 0;
};

struct NetworkSpec {
  int role = 1;  // 0 compressor, 1 decompressor, 2 stepper, 3 projector
  std::vector<LayerSpec> layers;
  std::vector<float> input_mean, input_std, output_mean, output_std;
};

struct SegmentSpec {
  std::string name;
  std::uint32_t offset = 0, size = 0;
};

struct ClipSpec {
  std::string name;
  std::uint32_t start = 0, end = 0;
};

struct ModelSpec {
  std::string identifier = "LMM1";
  std::uint32_t format_version = 1;
  std::string producer;
  std::vector<std::pair<std::string, std::string>> metadata;
  std::vector<std::string> names;
  std::vector<std::int16_t> parents;
  std::vector<float> offsets;
  float fps = 60.0f, source_fps = 0.0f;
  std::int16_t hips = -1, left_foot = -1, right_foot = -1, left_toe = -1, right_toe = -1;
  std::uint32_t x_size = 0, y_size = 0, z_size = 0;
  std::vector<SegmentSpec> x_segments, y_segments;
  std::vector<NetworkSpec> networks;
  bool has_database = false;
  std::uint32_t frames = 0;
  std::vector<ClipSpec> clips;
  std::optional<TensorSpec> db_x, db_z, db_y;
};

// Size-prefixed FlatBuffer with 64-byte aligned vectors.
std::vector<std::uint8_t> serialize(const ModelSpec& spec);
// Writes to PATH.tmp and renames, so a failure never leaves a partial file.
Status write_model_file(const std::string& path, const ModelSpec& spec);

// The standard layouts, from schemas/layouts.json (lmm_layouts.h, generated); joints counts the simulation bone.
std::vector<SegmentSpec> feature_segments(std::uint32_t* size);
std::vector<SegmentSpec> pose_segments(std::uint32_t joints, std::uint32_t* size);

}  // namespace lmm::tools
