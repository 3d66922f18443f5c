// Portable kernels with no explicit SIMD: the path for targets xsimd does not cover (armv7
// without NEON, for instance) and the baseline the SIMD paths are measured against. Same packed
// layout and the same order of operations per output as the SIMD paths.
#include <cmath>

#include "kernels/kernels.h"

namespace lmm::detail {
namespace {

inline float activate_scalar(float v, Activation activation) noexcept {
  switch (activation) {
    case Activation::ReLU:
      return v > 0.0f ? v : 0.0f;
    case Activation::ELU:
      return v > 0.0f ? v : std::exp(v) - 1.0f;
    case Activation::None:
      break;
  }
  return v;
}

// Blocks are one panel wide on this path (block_panels = 1).
void dense_row(const PackedDense& layer, const float* in, float* out, const std::uint32_t* idx,
               std::uint32_t count) noexcept {
  for (std::uint32_t p = 0; p < layer.panel_count(); ++p) {
    const float* panel = layer.block(p);
    float acc[kPanel];
    for (std::uint32_t l = 0; l < kPanel; ++l) acc[l] = layer.bias[p * kPanel + l];
    for (std::uint32_t c = 0; c < count; ++c) {
      const std::uint32_t i = idx ? idx[c] : c;
      const float x = in[i];
      const float* w = panel + std::size_t(i) * kPanel;
      for (std::uint32_t l = 0; l < kPanel; ++l) acc[l] += x * w[l];
    }
    for (std::uint32_t l = 0; l < kPanel; ++l) out[p * kPanel + l] = activate_scalar(acc[l], layer.activation);
  }
}

}  // namespace

template <>
const std::uint32_t Kernels<ScalarArch>::block_panels = 1;

template <>
void Kernels<ScalarArch>::dense_single(const PackedDense& layer, const float* in, float* out,
                                       std::uint32_t* nonzero) {
  if (!layer.skip_zero_inputs) {
    dense_row(layer, in, out, nullptr, layer.inputs);
    return;
  }
  std::uint32_t count = 0;
  for (std::uint32_t i = 0; i < layer.inputs; ++i) {
    nonzero[count] = i;
    count += (in[i] != 0.0f) ? 1u : 0u;
  }
  dense_row(layer, in, out, nonzero, count);
}

template <>
void Kernels<ScalarArch>::dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride,
                                      float* out, std::size_t out_stride, std::size_t rows) {
  for (std::size_t r = 0; r < rows; ++r) dense_row(layer, in + r * in_stride, out + r * out_stride, nullptr, layer.inputs);
}

}  // namespace lmm::detail
