// Loading and inspecting an lmm model file (schemas/lmm.fbs). A Model is immutable after load
// and may be shared by any number of threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>
#include "lmm/export.h"

#include "lmm/kernel_path.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/types.h"

namespace lmm {

namespace detail {
struct ModelAccess;  // the library's way in (lib/format/model_access.h)
}  // namespace detail

struct Segment {
  std::string name;
  std::uint32_t offset = 0;
  std::uint32_t size = 0;
};

struct LMM_API Layout {
  std::uint32_t size = 0;
  std::vector<Segment> segments;
  // nullptr when there is no segment of that name (a string_view: no allocation on the hot path).
  const Segment* find(std::string_view name) const noexcept;
};

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;    // parents[0] == -1, parents[j] < j
  std::vector<float> offsets;  // 3 per joint, metres
  float fps = 0.0f;
  float source_fps = 0.0f;
  int hips = -1, left_foot = -1, right_foot = -1, left_toe = -1, right_toe = -1;
  std::size_t joint_count() const noexcept { return parents.size(); }
};

struct LayerInfo {
  std::uint32_t inputs = 0;
  std::uint32_t outputs = 0;
  Activation activation = Activation::None;
  DType dtype = DType::F32;
  bool quantised_input = false;  // int8 activations with a calibrated scale
  float input_scale = 0.0f;
  int input_qmin = 0, input_qmax = 0;
  std::size_t parameter_bytes = 0;  // weights + scales + bias as stored
};

struct LMM_API NetworkInfo {
  NetworkRole role = NetworkRole::Decompressor;
  std::vector<LayerInfo> layers;
  std::uint32_t inputs() const noexcept { return layers.empty() ? 0 : layers.front().inputs; }
  std::uint32_t outputs() const noexcept { return layers.empty() ? 0 : layers.back().outputs; }
  std::size_t parameter_bytes = 0;  // layers + normalisation
  std::size_t multiply_adds() const noexcept;
  // Any int8 layer makes the network follow the format's int8 arithmetic; float32 layers may
  // sit among int8 ones (typically the first: its 8-bit input costs the most accuracy).
  bool has_int8_layers() const noexcept {
    for (const LayerInfo& l : layers)
      if (l.dtype == DType::I8) return true;
    return false;
  }
};

struct Clip {
  std::string name;
  std::uint32_t start = 0;
  std::uint32_t end = 0;
};

struct TensorInfo {
  bool present = false;
  DType dtype = DType::F32;
  std::uint32_t rows = 0, cols = 0;
  std::size_t bytes = 0;  // values + scales + offsets as stored
};

enum class Interpolation : std::uint8_t { Linear = 0, Hermite = 1 };

// "linear", "hermite".
const char* interpolation_name(Interpolation interpolation) noexcept;

// The latents stored at key frames only (instead of z per frame): a frame's z is interpolated
// between the keys around it, each latent dimension with its own bit width (schemas/lmm.fbs,
// LatentKeys, has the rules).
struct LatentKeysInfo {
  bool present = false;
  std::uint32_t stride = 0;  // 0: the file's mask places the keys
  Interpolation interpolation = Interpolation::Linear;
  std::uint32_t keys = 0;
  std::uint32_t bits_per_key = 0;
  std::vector<std::uint8_t> bits;  // per latent dimension
  std::size_t bytes = 0;           // packed values + bits + scales + offsets + mask, as stored
};

// Stored corrections of the decompressed poses of the frames the network does not bring within
// an error bound (schemas/lmm.fbs, Corrections): decompress_frame(s) add them.
struct CorrectionsInfo {
  bool present = false;
  std::uint32_t frames = 0;   // frames corrected
  std::uint32_t entries = 0;  // corrections (a frame may have more than one, applied in turn)
  std::size_t bytes = 0;      // frames + scales + values, as stored
};

struct DatabaseInfo {
  bool present = false;
  std::uint32_t frames = 0;
  std::vector<Clip> clips;
  TensorInfo x, z, y;
  LatentKeysInfo z_keys;  // present: the latents come from keys (z is absent)
  CorrectionsInfo y_corrections;
  // Whether the model can give every frame's latent (z per frame, or keys).
  bool has_latents() const noexcept { return z.present || z_keys.present; }
};

struct LoadOptions {
  // Which kernels decompress with this model (Auto: default_kernel_path()).
  KernelPath kernel_path = KernelPath::Auto;
  // Multiply only the non-zero inputs of float layers that follow a ReLU (single-pose kernels).
  // Off gives the dense product, for measuring what the skipping saves.
  bool skip_zero_inputs = true;
};

class LMM_API Model {
 public:
  // Reads the whole file into 64-byte aligned memory owned by the model.
  static Result<Model> load_file(const std::string& path, const LoadOptions& options = {});
  // Copies `bytes`; the caller's buffer may be freed afterwards. `name` appears in messages.
  static Result<Model> load_memory(Span<const std::uint8_t> bytes, const LoadOptions& options = {},
                                   const std::string& name = "<memory>");
  // Verifies `bytes` where they are and keeps reading them: no copy of the file. The buffer must
  // start on a 64-byte boundary (else InvalidArgument), and stay alive and unchanged for as long
  // as the model (an engine's memory-mapped or pak-file buffer). Only the repacked weights are
  // allocated.
  static Result<Model> load_borrowed(Span<const std::uint8_t> bytes, const LoadOptions& options = {},
                                     const std::string& name = "<memory>");

  // An empty model, to be assigned a loaded one (an engine component holds a Model and reloads
  // into it). Its accessors give zeros and empty lists; every call given it fails with
  // InvalidArgument.
  Model() noexcept;
  // Movable, not copyable; a moved-from Model is empty.
  Model(Model&&) noexcept;
  Model& operator=(Model&&) noexcept;
  ~Model();

  // Whether this is an empty model (default-constructed or moved from).
  bool empty() const noexcept { return impl_ == nullptr; }
  // The file's format_version (at most kFormatVersion; 0 for an empty model).
  std::uint32_t format_version() const noexcept;
  // What wrote the file (the trainer's name and version, for instance).
  const std::string& producer() const noexcept;
  // The file's free-form key/value pairs, in file order.
  const std::vector<std::pair<std::string, std::string>>& metadata() const noexcept;
  // The skeleton poses are decoded onto.
  const Skeleton& skeleton() const noexcept;
  // The layouts of the feature vector x and of the pose vector y.
  const Layout& x_layout() const noexcept;
  const Layout& y_layout() const noexcept;
  // Sizes of x, y and the latent z.
  std::uint32_t feature_size() const noexcept { return x_layout().size; }
  std::uint32_t pose_size() const noexcept { return y_layout().size; }
  std::uint32_t latent_size() const noexcept;
  // Every network of the file; network(role) is nullptr when the file has none of that role.
  const std::vector<NetworkInfo>& networks() const noexcept;
  const NetworkInfo* network(NetworkRole role) const noexcept;
  // The pose database stored with the model (database().present is false when there is none).
  const DatabaseInfo& database() const noexcept;
  // The kernel path this model decompresses with (LoadOptions::kernel_path, resolved).
  KernelPath kernel_path() const noexcept;
  // Bytes of the file as loaded.
  std::size_t file_bytes() const noexcept;
  // Bytes the loaded model holds beyond the file: weights repacked for the kernels.
  std::size_t packed_bytes() const noexcept;

  // What a loaded model holds; defined inside the library only (lib/format/model_impl.h).
  struct Impl;

 private:
  friend struct detail::ModelAccess;
  explicit Model(std::unique_ptr<Impl> impl) noexcept;
  // An empty model reads as a model with nothing in it (lib/format/load.cpp).
  const Impl& impl() const noexcept;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lmm
