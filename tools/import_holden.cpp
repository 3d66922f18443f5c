// lmm import-holden FILE.bin OUT.lmm: the reference implementation's network files
// (Motion-Matching's decompressor.bin, stepper.bin, projector.bin) as lmm models, so the runtime
// and the benchmarks can run that exact network. Their layout: four arrays (u32 n, n float32:
// input mean, input std, output mean, output std), u32 layer count, then per layer u32 rows,
// u32 cols, rows*cols float32 (input-major: the transpose of torch's Linear.weight), u32 n and n
// float32 of bias. ReLU follows every layer but the last.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"
#include "lmm/lmm.h"
#include "model_writer.h"

namespace lmm::tools {
namespace {

// The skeleton of the reference implementation's LaFAN1 database: the simulation bone and the
// 22 LaFAN1 joints, in BVH order (the order its pose vector uses).
const char* const kLafanNames[] = {
    "Simulation", "Hips",        "LeftUpLeg", "LeftLeg",       "LeftFoot", "LeftToe",      "RightUpLeg", "RightLeg",
    "RightFoot",  "RightToe",    "Spine",     "Spine1",        "Spine2",   "Neck",         "Head",       "LeftShoulder",
    "LeftArm",    "LeftForeArm", "LeftHand",  "RightShoulder", "RightArm", "RightForeArm", "RightHand"};
const std::int16_t kLafanParents[] = {-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21};

class Reader {
 public:
  explicit Reader(std::vector<std::uint8_t> bytes) : bytes_(std::move(bytes)) {}
  bool u32(std::uint32_t* v) {
    if (pos_ + 4 > bytes_.size()) return false;
    std::memcpy(v, bytes_.data() + pos_, 4);
    pos_ += 4;
    return true;
  }
  bool floats(std::uint64_t n, std::vector<float>* out) {
    if (n > (bytes_.size() - pos_) / 4) return false;
    out->resize(n);
    std::memcpy(out->data(), bytes_.data() + pos_, n * 4);
    pos_ += n * 4;
    return true;
  }
  bool array(std::vector<float>* out) {
    std::uint32_t n;
    return u32(&n) && floats(n, out);
  }
  std::size_t pos() const { return pos_; }
  std::size_t size() const { return bytes_.size(); }

 private:
  std::vector<std::uint8_t> bytes_;
  std::size_t pos_ = 0;
};

}  // namespace

int command_import_holden(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "usage: lmm import-holden FILE.bin OUT.lmm [--role decompressor|stepper|projector]\n\n"
        "Converts a network file of the reference implementation (Holden's Motion-Matching:\n"
        "decompressor.bin, stepper.bin, projector.bin) into an lmm model with the LaFAN1 skeleton,\n"
        "the standard x layout (27 features) and a latent of 32. The role defaults from the file name.\n");
    return 0;
  }
  std::vector<std::string> files;
  std::string role_name;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--role" && i + 1 < args.size()) {
      role_name = args[++i];
    } else if (args[i].rfind("--", 0) == 0) {
      std::fprintf(stderr, "lmm import-holden: unknown option '%s'\n", args[i].c_str());
      return 2;
    } else {
      files.push_back(args[i]);
    }
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "usage: lmm import-holden FILE.bin OUT.lmm [--role decompressor|stepper|projector]\n");
    return 2;
  }
  const std::string& in = files[0];
  if (role_name.empty()) {
    role_name = in.find("stepper") != std::string::npos     ? "stepper"
                : in.find("projector") != std::string::npos ? "projector"
                                                            : "decompressor";
  }
  int role = 1;
  if (role_name == "stepper") {
    role = 2;
  } else if (role_name == "projector") {
    role = 3;
  } else if (role_name != "decompressor") {
    std::fprintf(stderr, "lmm import-holden: unknown role '%s'\n", role_name.c_str());
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  if (!read_file(in, &bytes)) {
    std::fprintf(stderr, "lmm import-holden: %s: cannot read\n", in.c_str());
    return 1;
  }
  Reader r(std::move(bytes));
  NetworkSpec net;
  net.role = role;
  std::uint32_t layers = 0;
  if (!r.array(&net.input_mean) || !r.array(&net.input_std) || !r.array(&net.output_mean) ||
      !r.array(&net.output_std) || !r.u32(&layers) || layers == 0 || layers > 64) {
    std::fprintf(stderr, "lmm import-holden: %s: not a network file of the reference layout (bad header)\n",
                 in.c_str());
    return 1;
  }
  for (std::uint32_t l = 0; l < layers; ++l) {
    std::uint32_t rows = 0, cols = 0;
    std::vector<float> w, b;
    if (!r.u32(&rows) || !r.u32(&cols) || !r.floats(std::uint64_t(rows) * cols, &w) || !r.array(&b) ||
        b.size() != cols) {
      std::fprintf(stderr, "lmm import-holden: %s: layer %u is truncated or inconsistent\n", in.c_str(), l + 1);
      return 1;
    }
    LayerSpec layer;
    layer.inputs = rows;
    layer.outputs = cols;
    layer.activation = l + 1 < layers ? 1 : 0;
    layer.weight.rows = cols;
    layer.weight.cols = rows;
    layer.weight.f32.resize(w.size());
    for (std::uint32_t i = 0; i < rows; ++i)  // input-major -> [outputs, inputs]
      for (std::uint32_t o = 0; o < cols; ++o)
        layer.weight.f32[std::size_t(o) * rows + i] = w[std::size_t(i) * cols + o];
    layer.bias = std::move(b);
    net.layers.push_back(std::move(layer));
  }
  if (r.pos() != r.size()) {
    std::fprintf(stderr, "lmm import-holden: %s: %zu unexpected bytes after the last layer\n", in.c_str(),
                 r.size() - r.pos());
    return 1;
  }
  // The reference stores std 0 for constant dimensions. An input of std 0 is constant, so any
  // divisor gives the same (zero) normalised value: 1. An output of std 0 is always its mean,
  // which the format says as it is (an output std of 0); 1 would emit the raw, untrained value.
  for (float& s : net.input_std)
    if (!(s > 0.0f)) s = 1.0f;
  for (float& s : net.output_std)
    if (!(s >= 0.0f)) s = 0.0f;

  ModelSpec spec;
  spec.producer = "lmm import-holden " + in;
  spec.metadata = {{"source", in}, {"source_format", "Holden Motion-Matching network .bin"}};
  for (std::size_t j = 0; j < 23; ++j) {
    spec.names.push_back(kLafanNames[j]);
    spec.parents.push_back(kLafanParents[j]);
  }
  spec.offsets.assign(23 * 3, 0.0f);
  spec.fps = 60.0f;
  spec.source_fps = 30.0f;
  spec.hips = 1;
  spec.left_foot = 4;
  spec.right_foot = 8;
  spec.left_toe = 5;
  spec.right_toe = 9;
  spec.x_segments = feature_segments(&spec.x_size);
  spec.y_segments = pose_segments(23, &spec.y_size);
  spec.z_size = 32;
  spec.networks.push_back(std::move(net));
  Status st = write_model_file(files[1], spec);
  if (st) {
    auto check = Model::load_file(files[1]);
    if (!check) st = check.status();
  }
  if (!st) {
    std::fprintf(stderr, "lmm import-holden: %s\n", st.message().c_str());
    return 1;
  }
  std::printf("wrote %s: %s with %u layers\n", files[1].c_str(), role_name.c_str(), layers);
  return 0;
}

}  // namespace lmm::tools
