// The micro runtime: lmm's networks on a microcontroller (or anywhere a heap is not wanted). No
// call allocates, throws, reads a file or starts a thread. A model is read in place from a
// caller's buffer (a const array in flash), validated there once, and every call runs in a
// workspace the caller provides. Built alone by LMM_NO_HEAP=ON (the lmm_micro library), and
// also part of the full library.
//
// What it runs: every network of a .lmm file (float32 and int8 layers), the decompression of a
// database frame whose latents are stored per frame (and no pose corrections), and the decoding
// of a pose vector into global joint transforms. The int8 layers follow the format's
// arithmetic bit for bit (lib/kernels/int8_rules.h), on every kernel; float32 layers sum in
// float32 in input order, so they agree with the full runtime's SIMD paths within rounding.
// The full runtime (lmm/model.h) adds everything that needs a heap: the skeleton's names and the
// layouts' segments as strings, velocities and contacts, search, characters, latents at key
// frames.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lmm/error_code.h"
#include "lmm/export.h"
#include "lmm/quat.h"
#include "lmm/span.h"
#include "lmm/types.h"

namespace lmm::micro {

// The integer dot product of the int8 layers. Both give the same sums exactly.
enum class Kernel : int {
  Auto = 0,    // Dsp where the target has the Armv7E-M DSP instructions, else Scalar
  Scalar = 1,  // plain C++
  Dsp = 2,     // SXTB16 + SMLAD, two 16-bit multiply-accumulates per instruction (CMSIS-NN's
               // scheme); on targets without them, the same steps in portable code (for tests)
};

// "auto", "scalar" or "dsp".
LMM_API const char* kernel_name(Kernel kernel) noexcept;
// Whether the target has the DSP instructions (Auto then means Dsp).
LMM_API bool target_has_dsp() noexcept;

// An error code with a static message (never null; "ok" on success). `network` and `layer` say
// where, when the error is about one (-1 otherwise; layer counts from 1 as the full loader's
// messages do).
struct Error {
  ErrorCode code = ErrorCode::Ok;
  const char* message = "ok";
  int network = -1;  // a NetworkRole value
  int layer = -1;
  bool ok() const noexcept { return code == ErrorCode::Ok; }
  explicit operator bool() const noexcept { return ok(); }
};

// A validated model: a view of the caller's bytes, which must outlive it and stay unchanged.
// Plain data: copy it freely.
struct Model {
  const std::uint8_t* bytes = nullptr;
  std::size_t size = 0;
  const void* root = nullptr;  // the FlatBuffers root, verified
  std::uint32_t feature_size = 0, latent_size = 0, pose_size = 0;
  std::uint32_t joint_count = 0, frames = 0;  // frames: 0 without a database
  std::uint32_t networks = 0;                 // bit (1 << role) for each network present
  // Where decode_pose reads joint j's (j >= 1) local position and rotation in y: offsets of the y
  // layout's segments local_position and local_rotation_xform_xy, -1 when absent.
  std::int32_t pose_positions = -1, pose_rotations = -1;
  Kernel kernel = Kernel::Scalar;  // the kernel the calls use (never Auto)
  bool has(NetworkRole role) const noexcept { return (networks >> static_cast<int>(role)) & 1u; }
};

// Buffers must start on this boundary: floats are read in place (the exporter aligns every
// vector to 64 bytes from the start of the file, so a 4-byte-aligned buffer aligns them all).
inline constexpr std::size_t kBufferAlignment = 4;

// Checks `bytes` (a whole .lmm file) where they lie: the envelope and format version, the
// FlatBuffers verifier, and everything a network or a frame read relies on (shapes, lengths,
// finite and bounded scales, means and biases, int8 ranges, the skeleton's parents), with the
// bounds of the full loader (lib/format/bounds.h). The skeleton's names are not read, nor the
// layouts' segments but the two decode_pose reads. On
// success fills *out; on failure leaves it empty. Never allocates or copies.
LMM_API Error load(Span<const std::uint8_t> bytes, Model* out, Kernel kernel = Kernel::Auto) noexcept;

// A network's input and output counts.
struct NetworkShape {
  std::uint32_t inputs = 0, outputs = 0;
};
// Network `role`'s shape ({0, 0} when the model lacks it).
LMM_API NetworkShape network_shape(const Model& model, NetworkRole role) noexcept;

// The workspace, in floats, that the calls on network `role` need (0 when the model lacks it);
// workspace_floats(model) covers every network of the model.
LMM_API std::size_t workspace_floats(const Model& model, NetworkRole role) noexcept;
LMM_API std::size_t workspace_floats(const Model& model) noexcept;

// output = network(input), in the network's own units (normalised in, denormalised out).
// InvalidArgument for wrong sizes or a NaN/infinite input, WorkspaceTooSmall, MissingData,
// NonFinite when a finite input overflowed (output then holds it and is not to be used).
LMM_API Error evaluate(const Model& model, NetworkRole role, Span<const float> input, Span<float> output,
                       Span<float> workspace) noexcept;

// y (pose_size) = Decompressor(x (feature_size), z (latent_size)).
LMM_API Error decompress(const Model& model, Span<const float> x, Span<const float> z, Span<float> y,
                         Span<float> workspace) noexcept;

// y of database frame `frame`: its stored x and z through the Decompressor. Unsupported for a
// database that stores latents at key frames or pose corrections (the full runtime decodes
// those).
LMM_API Error decompress_frame(const Model& model, std::uint32_t frame, Span<float> y, Span<float> workspace) noexcept;

// A joint's global (character-space) transform, laid out as the C API's lmm_transform.
struct Transform {
  Quat rotation;
  Vec3 position;
};

// The global transforms of every joint (joint_count) of pose vector y (pose_size): joint 0, the
// simulation bone, at the origin; joints 1.. from y's local positions and rotations, then forward
// kinematics; the arithmetic of lmm::decode_pose (lib/pose/quat.cpp). MissingData when the y
// layout lacks the positions or rotations; InvalidArgument for wrong sizes or a NaN in y.
LMM_API Error decode_pose(const Model& model, Span<const float> y, Span<Transform> joints) noexcept;

}  // namespace lmm::micro
