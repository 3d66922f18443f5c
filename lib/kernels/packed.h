// Networks repacked at load into the layout the kernels stream.
//
// Float weights: output-blocked. Outputs are padded to whole panels of kPanel (16) with zero
// weights and bias (so padded outputs are exactly 0 after ReLU or ELU), and panels are grouped
// into blocks of `block_panels` panels, the number of accumulator registers the kernel path
// keeps. Block b holds, for every input i, the weights of its outputs contiguously:
//   weights[block_offset(b) + i * block_width(b) + k] = W[b * block_panels * kPanel + k][i]
// so one input costs one broadcast and block_width / lanes FMAs streaming one contiguous,
// aligned run of memory, and skipping a zero input skips that whole run.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/int8_rules.h"
#include "lmm/types.h"
#include "util/aligned.h"

namespace lmm::detail {

constexpr std::uint32_t kPanel = 16;

inline std::uint32_t pad_to_panel(std::uint32_t n) noexcept { return (n + kPanel - 1) / kPanel * kPanel; }

struct PackedDense {
  std::uint32_t inputs = 0;
  std::uint32_t outputs = 0;
  std::uint32_t outputs_padded = 0;
  Activation activation = Activation::None;
  // The input comes out of a ReLU, so about half of it is zero: the single-pose kernel then
  // multiplies only the non-zero inputs.
  bool skip_zero_inputs = false;
  std::uint32_t block_panels = 1;
  AlignedVector<float> weights;  // blocks, as above
  AlignedVector<float> bias;     // [outputs_padded]

  std::uint32_t panel_count() const noexcept { return outputs_padded / kPanel; }
  std::uint32_t block_count() const noexcept { return (panel_count() + block_panels - 1) / block_panels; }
  std::uint32_t block_width(std::uint32_t b) const noexcept {
    const std::uint32_t left = panel_count() - b * block_panels;
    return (left < block_panels ? left : block_panels) * kPanel;
  }
  const float* block(std::uint32_t b) const noexcept {
    return weights.data() + std::size_t(b) * block_panels * kPanel * inputs;
  }
};

// int8 weights (symmetric, per output channel) and int8 activations. Inputs are taken in groups
// of 4 (the dot-product instructions' width), padded with zero weights; outputs are padded to
// panels of 16 and grouped into blocks as for float. Block b holds, for every group g, for every
// output k of the block, the 4 weights of that group:
//   weights[block_offset(b) + (g * block_width(b) + k) * 4 + j] = W[first(b) + k][4 g + j]
// so one group costs one broadcast of 4 input bytes and one dot-product instruction per register.
// out[o] = float(sum_i q_i w_oi) * scale[o] + bias[o] with scale[o] = s_w[o] * s_in (the format's
// arithmetic, reproduced bit for bit by every path).
struct PackedDenseI8 {
  std::uint32_t inputs = 0, inputs_padded = 0;
  std::uint32_t outputs = 0, outputs_padded = 0;
  Activation activation = Activation::None;
  float input_scale = 1.0f, inverse_input_scale = 1.0f;
  int qmin = -kInt8Max, qmax = kInt8Max;
  std::uint32_t block_panels = 1;
  AlignedVector<std::int8_t> weights;
  AlignedVector<float> scale;               // [outputs_padded], 0 in the padding
  AlignedVector<float> bias;                // [outputs_padded]
  AlignedVector<std::int32_t> weight_sums;  // [outputs_padded]: sum_i w_oi, for inputs offset by 128
  // The network's output de-normalisation, in the last layer's epilogue after its activation
  // (denormalise: out * std + mean); empty in other layers. [outputs_padded], 0 in the padding.
  AlignedVector<float> output_std, output_mean;

  std::uint32_t groups() const noexcept { return inputs_padded / kInt8Group; }
  std::uint32_t panel_count() const noexcept { return outputs_padded / kPanel; }
  std::uint32_t block_count() const noexcept { return (panel_count() + block_panels - 1) / block_panels; }
  std::uint32_t block_width(std::uint32_t b) const noexcept {
    const std::uint32_t left = panel_count() - b * block_panels;
    return (left < block_panels ? left : block_panels) * kPanel;
  }
  const std::int8_t* block(std::uint32_t b) const noexcept {
    return weights.data() + std::size_t(b) * block_panels * kPanel * inputs_padded;
  }
};

// One layer of a network with int8 layers: which list holds it, and where.
struct PackedStep {
  bool is_float = false;
  std::uint32_t index = 0;
};

struct PackedNetwork {
  NetworkRole role = NetworkRole::Decompressor;
  std::vector<PackedDense> layers;       // float layers
  std::vector<PackedDenseI8> layers_i8;  // int8 layers (then no normalisation is folded)
  // Every layer in order. In a network with int8 layers, a float32 layer (typically the first,
  // whose 8-bit input would cost the most accuracy) takes and gives float activations.
  std::vector<PackedStep> steps;
  std::vector<float> input_mean, input_std;
  std::uint32_t inputs = 0;
  std::uint32_t outputs = 0;
  std::uint32_t max_width_padded = 0;  // widest layer output (or input), padded
  bool int8() const noexcept { return !layers_i8.empty(); }
  // Output de-normalisation that could not be folded into the last layer (it has an activation).
  std::vector<float> output_mean, output_std;
  std::size_t bytes() const noexcept;
};

}  // namespace lmm::detail
