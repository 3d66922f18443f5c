// What a loaded Model holds: the file bytes (64-byte aligned, owned), views into them, the
// decoded descriptive parts, and the networks repacked for the kernels.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "format/tensor_view.h"
#include "kernels/kernels.h"
#include "kernels/packed.h"
#include "lmm/model.h"
#include "lmm_generated.h"
#include "util/aligned.h"

namespace lmm {

namespace detail {

// The latents at key frames, read in place from the file bytes, with what the loader derives
// once: every key's frame, which keys end a clip, and each dimension's bit offset in a key.
struct KeysView {
  Interpolation interpolation = Interpolation::Linear;
  std::uint32_t dims = 0, bits_per_key = 0;
  const std::uint8_t* bits = nullptr;
  const float* scales = nullptr;
  const float* offsets = nullptr;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
  std::vector<std::uint32_t> key_frame;   // ascending
  std::vector<std::uint8_t> clip_edge;    // per key: kClipFirst | kClipLast
  std::vector<std::uint32_t> bit_offset;  // per dimension, within a key
  static constexpr std::uint8_t kClipFirst = 1, kClipLast = 2;
  bool present() const noexcept { return data != nullptr; }
};

// The pose corrections, read in place: value k of frame frames[i]'s y gains
// (scales[i] * column_scales[k]) * values[i * cols + k].
struct CorrectionsView {
  const std::uint32_t* frames = nullptr;
  const float* scales = nullptr;
  const float* column_scales = nullptr;
  const std::int8_t* values = nullptr;
  std::uint32_t count = 0, cols = 0;
};

// Where decode_pose finds each part of y (offsets into y, -1 when absent). Joint 0, the
// simulation bone, is not stored: per-joint segments cover joints 1 .. J-1.
struct PoseLayout {
  int local_position = -1;
  int local_rotation_xform_xy = -1;
  int local_velocity = -1;
  int local_angular_velocity = -1;
  int root_velocity = -1;
  int root_angular_velocity = -1;
  int contacts = -1;
  std::string problem;  // why y cannot be decoded into a Pose; empty when it can
};

}  // namespace detail

struct Model::Impl {
  std::string name;                           // the file path or the caller's name, for messages
  detail::AlignedVector<std::uint8_t> bytes;  // the file, when the model owns it
  // The file's bytes: bytes.data(), or the caller's buffer (Model::load_borrowed).
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  const fb::Model* root = nullptr;

  std::string producer;
  std::vector<std::pair<std::string, std::string>> metadata;
  Skeleton skeleton;
  Layout x_layout, y_layout;
  std::uint32_t z_size = 0;
  std::vector<NetworkInfo> networks;
  std::array<const fb::Network*, kNetworkRoleCount> network_by_role{};  // indexed by NetworkRole
  detail::PoseLayout pose_layout;
  DatabaseInfo database;
  detail::TensorView db_x, db_z, db_y;
  detail::KeysView db_keys;
  detail::CorrectionsView db_corrections;

  KernelPath path = KernelPath::Scalar;
  const detail::KernelSet* kernels = nullptr;
  std::array<std::unique_ptr<detail::PackedNetwork>, kNetworkRoleCount> packed;  // indexed by NetworkRole

  const detail::PackedNetwork* packed_network(NetworkRole role) const noexcept {
    return packed[static_cast<int>(role)].get();
  }
};

namespace detail {

// Semantic checks after the FlatBuffers verifier; fills the descriptive parts of `impl`.
Status validate_model(Model::Impl& impl);
// Checks the database's LatentKeys (present) against the frames and clips, and fills the info and
// the view (keys.cpp).
Status check_latent_keys(const fb::LatentKeys* k, std::uint32_t frames, std::uint32_t z_size,
                         const std::vector<Clip>& clips, LatentKeysInfo* info, KeysView* view);
// The latent of `frame` (< frames) from the keys, into dst (dims floats). Never allocates.
void keyed_latent(const KeysView& k, std::uint32_t frame, float* dst) noexcept;
// Checks the database's Corrections (present) and fills the info and the view (keys.cpp).
Status check_corrections(const fb::Corrections* c, std::uint32_t frames, std::uint32_t y_size, CorrectionsInfo* info,
                         CorrectionsView* view);
// Adds frame `frame`'s corrections, if it has any, to its pose vector y (cols floats), in order.
void correct_pose(const CorrectionsView& c, std::uint32_t frame, float* y) noexcept;
// Repacks every float network for the kernels.
Status pack_networks(Model::Impl& impl, const LoadOptions& options);

}  // namespace detail
}  // namespace lmm
