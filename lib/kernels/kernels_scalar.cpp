// Portable kernels with no explicit SIMD: the path for targets xsimd does not cover (armv7
// without NEON, for instance) and the baseline the SIMD paths are measured against. Same packed
// layout and the same order of operations per output as the SIMD paths.
#include <cmath>
#include <cstring>

#include "kernels/int8_rules.h"
#include "kernels/kernels.h"
#include "kernels/search_impl.hpp"

namespace lmm::detail {
namespace {

inline float activate_scalar(float v, Activation activation) noexcept {
  switch (activation) {
    case Activation::ReLU: return v > 0.0f ? v : 0.0f;
    case Activation::ELU: return v > 0.0f ? v : std::exp(v) - 1.0f;
    case Activation::None: break;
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
void Kernels<ScalarArch>::dense_single(const PackedDense& layer, const float* in, float* out, std::uint32_t* nonzero) {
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
void Kernels<ScalarArch>::dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride, float* out,
                                      std::size_t out_stride, std::size_t rows) {
  for (std::size_t r = 0; r < rows; ++r)
    dense_row(layer, in + r * in_stride, out + r * out_stride, nullptr, layer.inputs);
}

bool all_finite_portable(const float* v, std::size_t n) noexcept {
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, v + i, sizeof bits);
    bad |= static_cast<std::uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  return bad == 0;
}

template <>
bool Kernels<ScalarArch>::all_finite(const float* v, std::size_t n) {
  return all_finite_portable(v, n);
}

// int8 without SIMD: the same packed layout, the same arithmetic as the reference.
namespace {

void quantise_row_scalar(const PackedDenseI8& layer, const float* in, std::int8_t* q) noexcept {
  for (std::uint32_t i = 0; i < layer.inputs; ++i)
    q[i] = static_cast<std::int8_t>(quantise(in[i], layer.inverse_input_scale, layer.qmin, layer.qmax));
  for (std::uint32_t i = layer.inputs; i < layer.inputs_padded; ++i) q[i] = 0;
}

void dense_i8_row(const PackedDenseI8& layer, const std::int8_t* q, float* out) noexcept {
  for (std::uint32_t b = 0; b < layer.block_count(); ++b) {
    const std::uint32_t width = layer.block_width(b), first = b * layer.block_panels * kPanel;
    const std::int8_t* block = layer.block(b);
    for (std::uint32_t k = 0; k < width; ++k) {
      std::int32_t acc = 0;
      for (std::uint32_t g = 0; g < layer.groups(); ++g) {
        const std::int8_t* w = block + (std::size_t(g) * width + k) * kInt8Group;
        for (std::uint32_t j = 0; j < kInt8Group; ++j) acc += std::int32_t(q[kInt8Group * g + j]) * std::int32_t(w[j]);
      }
      const std::uint32_t o = first + k;
      out[o] = activate_scalar(dequantise(acc, layer.scale[o], layer.bias[o]), layer.activation);
      if (!layer.output_std.empty()) out[o] = denormalise(out[o], layer.output_std[o], layer.output_mean[o]);
    }
  }
}

}  // namespace

template <>
const std::uint32_t KernelsI8<ScalarI8>::block_panels = 1;

template <>
void KernelsI8<ScalarI8>::dense_single(const PackedDenseI8& layer, const float* in, float* out,
                                       std::uint8_t* quantised) {
  std::int8_t* q = reinterpret_cast<std::int8_t*>(quantised);
  quantise_row_scalar(layer, in, q);
  dense_i8_row(layer, q, out);
}

template <>
void KernelsI8<ScalarI8>::dense_batch(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                                      std::size_t out_stride, std::size_t rows, std::uint8_t* quantised) {
  std::int8_t* q = reinterpret_cast<std::int8_t*>(quantised);
  for (std::size_t r = 0; r < rows; ++r) {
    quantise_row_scalar(layer, in + r * in_stride, q);
    dense_i8_row(layer, q, out + r * out_stride);
  }
}

const KernelSet& kernel_set_Scalar() noexcept {
  static const KernelSet set = make_set<Kernels<ScalarArch>, KernelsI8<ScalarI8>, SearchKernels>(KernelPath::Scalar);
  return set;
}

}  // namespace lmm::detail
