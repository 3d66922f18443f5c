// Networks repacked at load into the layout the kernels stream.
//
// Float weights: output-blocked panels of kPanel outputs. Panel p holds, for every input i, the
// kPanel weights of outputs [p*kPanel, p*kPanel + kPanel) contiguously:
//   panels[(p * inputs + i) * kPanel + lane] = W[p * kPanel + lane][i]
// so a matrix-vector product is one broadcast of input i and kPanel/lanes FMAs from one
// contiguous, aligned run, for any register width (4, 8 or 16 floats). Outputs are padded to a
// whole panel with zero weights and bias, so padded outputs are exactly 0 after ReLU or ELU.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "lmm/model.h"
#include "util/aligned.h"

namespace lmm::detail {

constexpr std::uint32_t kPanel = 16;

inline std::uint32_t pad_to_panel(std::uint32_t n) noexcept {
  return (n + kPanel - 1) / kPanel * kPanel;
}

struct PackedDense {
  std::uint32_t inputs = 0;
  std::uint32_t outputs = 0;
  std::uint32_t outputs_padded = 0;
  Activation activation = Activation::None;
  // The input comes out of a ReLU, so about half of it is zero: the single-pose kernel then
  // multiplies only the non-zero inputs.
  bool skip_zero_inputs = false;
  AlignedVector<float> panels;  // [outputs_padded / kPanel][inputs][kPanel]
  AlignedVector<float> bias;    // [outputs_padded]

  std::uint32_t panel_count() const noexcept { return outputs_padded / kPanel; }
};

struct PackedNetwork {
  NetworkRole role = NetworkRole::Decompressor;
  std::vector<PackedDense> layers;
  std::uint32_t inputs = 0;
  std::uint32_t outputs = 0;
  std::uint32_t max_width_padded = 0;  // widest layer output, padded
  // Output de-normalisation that could not be folded into the last layer (it has an activation).
  std::vector<float> output_mean, output_std;
  std::size_t bytes() const noexcept;
};

}  // namespace lmm::detail
