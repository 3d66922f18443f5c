// lmm import-holden FILE.bin OUT.lmm: the reference implementation's network files
// (Motion-Matching's decompressor.bin, stepper.bin, projector.bin) as lmm models, so the runtime
// and the benchmarks can run that exact network. Their layout: four arrays (u32 n, n float32:
// input mean, input std, output mean, output std), u32 layer count, then per layer u32 rows,
// u32 cols, rows*cols float32 (input-major: the transpose of torch's Linear.weight), u32 n and n
// float32 of bias. ReLU follows every layer but the last.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "files.h"
#include "format/bounds.h"
#include "lmm/lmm.h"
#include "model_writer.h"

namespace lmm::tools {
namespace {

// The skeleton of the reference implementation's LaFAN1 database: the simulation bone and the
// 22 LaFAN1 joints, in BVH order (the order its pose vector uses), 60 Hz from 30 Hz takes.
const char* const kLafanNames[] = {
    "Simulation", "Hips",        "LeftUpLeg", "LeftLeg",       "LeftFoot", "LeftToe",      "RightUpLeg", "RightLeg",
    "RightFoot",  "RightToe",    "Spine",     "Spine1",        "Spine2",   "Neck",         "Head",       "LeftShoulder",
    "LeftArm",    "LeftForeArm", "LeftHand",  "RightShoulder", "RightArm", "RightForeArm", "RightHand"};
const std::int16_t kLafanParents[] = {-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21};
constexpr std::size_t kLafanJoints = std::size(kLafanNames);
static_assert(std::size(kLafanParents) == kLafanJoints);
constexpr float kLafanFps = 60.0f, kLafanSourceFps = 30.0f;
constexpr std::uint32_t kHoldenLatent = 32;  // the reference compressor's latent size
constexpr std::uint32_t kMaxLayers = 64;     // more means the header is not a layer count
constexpr NetworkRole kRoles[] = {NetworkRole::Decompressor, NetworkRole::Stepper, NetworkRole::Projector};
constexpr const char* kUsage = "usage: lmm import-holden FILE.bin OUT.lmm [--role decompressor|stepper|projector]\n";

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
    if (n > 0) std::memcpy(out->data(), bytes_.data() + pos_, n * 4);  // an empty vector's data() may be null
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

struct Options {
  std::string in, out, role;
};

// 0 when the arguments make Options, else the exit code (2: bad usage).
int parse(const std::vector<std::string>& args, Options* o) {
  std::vector<std::string> files;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--role" && i + 1 < args.size()) {
      o->role = args[++i];
    } else if (args[i].rfind("--", 0) == 0) {
      std::fprintf(stderr, "lmm import-holden: unknown option '%s'\n", args[i].c_str());
      return 2;
    } else {
      files.push_back(args[i]);
    }
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  o->in = files[0];
  o->out = files[1];
  if (o->role.empty()) {  // from the file name, as the reference names its files
    o->role = network_role_name(NetworkRole::Decompressor);
    for (NetworkRole r : kRoles)
      if (o->in.find(network_role_name(r)) != std::string::npos) o->role = network_role_name(r);
  }
  return 0;
}

// The reference's network file as a NetworkSpec; empty when it reads, else what is wrong.
std::string read_network(Reader& r, NetworkSpec* net) {
  std::uint32_t layers = 0;
  if (!r.array(&net->input_mean) || !r.array(&net->input_std) || !r.array(&net->output_mean) ||
      !r.array(&net->output_std) || !r.u32(&layers) || layers == 0 || layers > kMaxLayers)
    return "not a network file of the reference layout (bad header)";
  for (std::uint32_t l = 0; l < layers; ++l) {
    std::uint32_t rows = 0, cols = 0;
    std::vector<float> w, b;
    if (!r.u32(&rows) || !r.u32(&cols) || !r.floats(std::uint64_t(rows) * cols, &w) || !r.array(&b) || b.size() != cols)
      return "layer " + std::to_string(l + 1) + " is truncated or inconsistent";
    if (rows == 0 || cols == 0) return "layer " + std::to_string(l + 1) + " has no inputs or no outputs";
    LayerSpec layer;
    layer.inputs = rows;
    layer.outputs = cols;
    layer.activation = static_cast<int>(l + 1 < layers ? Activation::ReLU : Activation::None);
    layer.weight.rows = cols;
    layer.weight.cols = rows;
    layer.weight.f32.resize(w.size());
    for (std::uint32_t i = 0; i < rows; ++i)  // input-major -> [outputs, inputs]
      for (std::uint32_t o = 0; o < cols; ++o)
        layer.weight.f32[std::size_t(o) * rows + i] = w[std::size_t(i) * cols + o];
    layer.bias = std::move(b);
    net->layers.push_back(std::move(layer));
  }
  if (r.pos() != r.size()) return std::to_string(r.size() - r.pos()) + " unexpected bytes after the last layer";
  // The reference stores std 0 (or a rounding error of it, 1.4e-15) for constant dimensions. An
  // input that constant is its mean, so any divisor gives the same (zero) normalised value: 1. An
  // output that constant is always its mean, which the format says as it is (an output std of 0);
  // 1 would emit the raw, untrained value. Both below the loader's smallest scale.
  for (float& s : net->input_std)
    if (!(s >= detail::kMinScale)) s = 1.0f;
  for (float& s : net->output_std)
    if (!(s >= detail::kMinScale)) s = 0.0f;
  return {};
}

// The reference's stepper outputs velocities per second: its controller integrates them as
// x += dt * output with dt = 1 / 60. lmm's Stepper gives the per-frame delta (x_next = x + dx,
// no dt anywhere), so the output normalisation is scaled by one frame at the LaFAN1 rate: the
// network then outputs output * std / 60 + mean / 60, the reference's velocity times dt.
void velocities_to_per_frame_deltas(NetworkSpec* net) {
  for (float& m : net->output_mean) m /= kLafanFps;
  for (float& s : net->output_std) s /= kLafanFps;
}

std::int16_t lafan_joint(const char* name) {
  for (std::size_t j = 0; j < kLafanJoints; ++j)
    if (std::strcmp(kLafanNames[j], name) == 0) return static_cast<std::int16_t>(j);
  return -1;
}

// The reference's LaFAN1 skeleton and the standard layouts (its offsets are not in the file: 0).
void lafan_skeleton(ModelSpec* spec) {
  spec->names.assign(std::begin(kLafanNames), std::end(kLafanNames));
  spec->parents.assign(std::begin(kLafanParents), std::end(kLafanParents));
  spec->offsets.assign(kLafanJoints * 3, 0.0f);
  spec->fps = kLafanFps;
  spec->source_fps = kLafanSourceFps;
  spec->hips = lafan_joint("Hips");
  spec->left_foot = lafan_joint("LeftFoot");
  spec->right_foot = lafan_joint("RightFoot");
  spec->left_toe = lafan_joint("LeftToe");
  spec->right_toe = lafan_joint("RightToe");
  spec->x_segments = feature_segments(&spec->x_size);
  spec->y_segments = pose_segments(kLafanJoints, &spec->y_size);
  spec->z_size = kHoldenLatent;
}

}  // namespace

int command_import_holden(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "%s\n"
        "Converts a network file of the reference implementation (Holden's Motion-Matching:\n"
        "decompressor.bin, stepper.bin, projector.bin) into an lmm model with the LaFAN1 skeleton,\n"
        "the standard x layout and a latent of %u. The role defaults from the file name\n"
        "(decompressor when it names none). A stepper's outputs, velocities per second in the\n"
        "reference, are stored as per-frame deltas (divided by its %g fps).\n",
        kUsage, kHoldenLatent, double(kLafanFps));
    return 0;
  }
  Options o;
  if (const int code = parse(args, &o)) return code;
  NetworkSpec net;
  NetworkRole role;
  if (!parse_network_role(o.role, &role) || std::find(std::begin(kRoles), std::end(kRoles), role) == std::end(kRoles)) {
    std::fprintf(stderr, "lmm import-holden: unknown role '%s'\n", o.role.c_str());
    return 2;
  }
  net.role = static_cast<int>(role);
  if (same_file(o.out, o.in)) {
    std::fprintf(stderr, "lmm import-holden: %s is the input; refusing to overwrite it\n", o.out.c_str());
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  if (!read_file(o.in, &bytes)) {
    std::fprintf(stderr, "lmm import-holden: %s: cannot read\n", o.in.c_str());
    return 1;
  }
  Reader r(std::move(bytes));
  if (const std::string problem = read_network(r, &net); !problem.empty()) {
    std::fprintf(stderr, "lmm import-holden: %s: %s\n", o.in.c_str(), problem.c_str());
    return 1;
  }
  if (role == NetworkRole::Stepper) velocities_to_per_frame_deltas(&net);
  const std::size_t layers = net.layers.size();
  ModelSpec spec;
  spec.producer = "lmm import-holden " + o.in;
  spec.metadata = {{"source", o.in}, {"source_format", "Holden Motion-Matching network .bin"}};
  lafan_skeleton(&spec);
  spec.networks.push_back(std::move(net));
  Status st = write_model_file(o.out, spec);
  if (st) {
    auto check = Model::load_file(o.out);
    if (!check) st = check.status();
  }
  if (!st) {
    std::fprintf(stderr, "lmm import-holden: %s\n", st.message().c_str());
    return 1;
  }
  std::printf("wrote %s: %s with %zu layers\n", o.out.c_str(), o.role.c_str(), layers);
  return 0;
}

}  // namespace lmm::tools
