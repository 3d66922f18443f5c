// Dense-layer kernel bodies, generic over an xsimd architecture. Included only by the
// per-instruction-set translation units (kernels_<isa>.cpp), each compiled with its own flags and
// ending in an explicit instantiation of Kernels<Arch>. Each includer defines, before including:
//   LMM_SINGLE_ACCUMULATORS  registers of accumulators in the matrix-vector kernel
//   LMM_BATCH_ROWS           rows (characters) in the matrix-matrix register tile
//   LMM_BATCH_REGS           registers of outputs in the matrix-matrix register tile
// Helpers sit in an anonymous namespace: TUs built with different instruction sets must never
// share an inline function, or the linker could hand an AVX-512 copy to the SSE2 path.
#pragma once

#include <cstddef>
#include <cstdint>

#include <xsimd/xsimd.hpp>

#include "kernels/kernels.h"

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

namespace lmm::detail {
namespace {

template <class B>
inline B activate(const B& v, Activation activation) noexcept {
  switch (activation) {
    case Activation::ReLU:
      return xsimd::max(v, B(0.0f));
    case Activation::ELU:
      return xsimd::select(v > B(0.0f), v, xsimd::exp(v) - B(1.0f));
    case Activation::None:
      break;
  }
  return v;
}

// Indices of the non-zero entries of in[0 .. n), in order; returns their count. NaN counts as
// non-zero so that it propagates exactly as in the dense product.
inline std::uint32_t compact_nonzero(const float* in, std::uint32_t n, std::uint32_t* idx) noexcept {
  std::uint32_t count = 0;
  std::uint32_t i = 0;
#if defined(__AVX512F__)
  const __m512i step = _mm512_set1_epi32(16);
  __m512i lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (; i + 16 <= n; i += 16) {
    const __mmask16 nz = _mm512_cmp_ps_mask(_mm512_loadu_ps(in + i), _mm512_setzero_ps(), _CMP_NEQ_UQ);
    _mm512_storeu_si512(idx + count, _mm512_maskz_compress_epi32(nz, lanes));
    count += static_cast<std::uint32_t>(__builtin_popcount(nz));
    lanes = _mm512_add_epi32(lanes, step);
  }
#elif defined(__AVX2__)
  for (; i + 8 <= n; i += 8) {
    unsigned nz = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(in + i), _mm256_setzero_ps(), _CMP_NEQ_UQ)));
    while (nz) {
      idx[count++] = i + static_cast<std::uint32_t>(__builtin_ctz(nz));
      nz &= nz - 1;
    }
  }
#endif
  for (; i < n; ++i) {
    idx[count] = i;
    count += (in[i] != 0.0f) ? 1u : 0u;
  }
  return count;
}

// One pass of the matrix-vector product over G consecutive panels.
template <class Arch, int G>
inline void single_pass(const float* panels, std::size_t panel_stride, const float* bias,
                        const float* in, const std::uint32_t* idx, std::uint32_t count, float* out,
                        Activation activation) noexcept {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  constexpr int R = static_cast<int>(kPanel) / W;
  constexpr int K = G * R;
  B acc[K];
  for (int k = 0; k < K; ++k) acc[k] = B::load_aligned(bias + k * W);
  if (idx != nullptr) {
    for (std::uint32_t c = 0; c < count; ++c) {
      const std::uint32_t i = idx[c];
      const B x(in[i]);
      const float* w = panels + std::size_t(i) * kPanel;
      for (int g = 0; g < G; ++g)
        for (int r = 0; r < R; ++r)
          acc[g * R + r] = xsimd::fma(x, B::load_aligned(w + g * panel_stride + r * W), acc[g * R + r]);
    }
  } else {
    for (std::uint32_t i = 0; i < count; ++i) {
      const B x(in[i]);
      const float* w = panels + std::size_t(i) * kPanel;
      for (int g = 0; g < G; ++g)
        for (int r = 0; r < R; ++r)
          acc[g * R + r] = xsimd::fma(x, B::load_aligned(w + g * panel_stride + r * W), acc[g * R + r]);
    }
  }
  for (int k = 0; k < K; ++k) activate(acc[k], activation).store_aligned(out + k * W);
}

template <class Arch, int G>
inline void single_remainder(int left, const float* panels, std::size_t panel_stride,
                             const float* bias, const float* in, const std::uint32_t* idx,
                             std::uint32_t count, float* out, Activation activation) noexcept {
  if constexpr (G > 0) {
    if (left == G) {
      single_pass<Arch, G>(panels, panel_stride, bias, in, idx, count, out, activation);
    } else {
      single_remainder<Arch, G - 1>(left, panels, panel_stride, bias, in, idx, count, out, activation);
    }
  }
}

// One register tile of the matrix-matrix product: ROWS inputs x REGS registers of outputs.
template <class Arch, int ROWS, int REGS>
inline void batch_tile(const float* panels, std::size_t panel_stride, const float* bias,
                       std::uint32_t inputs, const float* in, std::size_t in_stride, float* out,
                       std::size_t out_stride, Activation activation) noexcept {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  const float* wbase[REGS];
  for (int c = 0; c < REGS; ++c)
    wbase[c] = panels + std::size_t(c * W / static_cast<int>(kPanel)) * panel_stride + (c * W) % kPanel;
  B acc[ROWS][REGS];
  for (int c = 0; c < REGS; ++c) {
    const B b = B::load_aligned(bias + c * W);
    for (int r = 0; r < ROWS; ++r) acc[r][c] = b;
  }
  for (std::uint32_t i = 0; i < inputs; ++i) {
    B w[REGS];
    for (int c = 0; c < REGS; ++c) w[c] = B::load_aligned(wbase[c] + std::size_t(i) * kPanel);
    for (int r = 0; r < ROWS; ++r) {
      const B x(in[r * in_stride + i]);
      for (int c = 0; c < REGS; ++c) acc[r][c] = xsimd::fma(x, w[c], acc[r][c]);
    }
  }
  for (int r = 0; r < ROWS; ++r)
    for (int c = 0; c < REGS; ++c) activate(acc[r][c], activation).store_unaligned(out + r * out_stride + c * W);
}

template <class Arch, int ROWS, int REGS>
inline void batch_rows_remainder(std::size_t left, const float* panels, std::size_t panel_stride,
                                 const float* bias, std::uint32_t inputs, const float* in,
                                 std::size_t in_stride, float* out, std::size_t out_stride,
                                 Activation activation) noexcept {
  if constexpr (ROWS > 0) {
    if (left == ROWS) {
      batch_tile<Arch, ROWS, REGS>(panels, panel_stride, bias, inputs, in, in_stride, out, out_stride, activation);
    } else {
      batch_rows_remainder<Arch, ROWS - 1, REGS>(left, panels, panel_stride, bias, inputs, in,
                                                 in_stride, out, out_stride, activation);
    }
  }
}

template <class Arch, int REGS>
inline void batch_columns(const PackedDense& layer, std::uint32_t first_panel, const float* in,
                          std::size_t in_stride, float* out, std::size_t out_stride,
                          std::size_t rows) noexcept {
  constexpr int ROWS = LMM_BATCH_ROWS;
  const std::size_t panel_stride = std::size_t(layer.inputs) * kPanel;
  const float* panels = layer.panels.data() + first_panel * panel_stride;
  const float* bias = layer.bias.data() + first_panel * kPanel;
  float* out_cols = out + first_panel * kPanel;
  std::size_t r = 0;
  for (; r + ROWS <= rows; r += ROWS)
    batch_tile<Arch, ROWS, REGS>(panels, panel_stride, bias, layer.inputs, in + r * in_stride, in_stride,
                                 out_cols + r * out_stride, out_stride, layer.activation);
  if (r < rows)
    batch_rows_remainder<Arch, ROWS - 1, REGS>(rows - r, panels, panel_stride, bias, layer.inputs,
                                               in + r * in_stride, in_stride, out_cols + r * out_stride,
                                               out_stride, layer.activation);
}

}  // namespace

template <class Arch>
void Kernels<Arch>::dense_single(const PackedDense& layer, const float* in, float* out,
                                 std::uint32_t* nonzero) {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  static_assert(kPanel % W == 0, "a panel must be a whole number of registers");
  constexpr int R = static_cast<int>(kPanel) / W;
  constexpr int G = LMM_SINGLE_ACCUMULATORS / R > 0 ? LMM_SINGLE_ACCUMULATORS / R : 1;

  const std::uint32_t* idx = nullptr;
  std::uint32_t count = layer.inputs;
  if (layer.skip_zero_inputs) {
    count = compact_nonzero(in, layer.inputs, nonzero);
    idx = nonzero;
  }
  const std::size_t panel_stride = std::size_t(layer.inputs) * kPanel;
  const int panels = static_cast<int>(layer.panel_count());
  int p = 0;
  for (; p + G <= panels; p += G)
    single_pass<Arch, G>(layer.panels.data() + p * panel_stride, panel_stride, layer.bias.data() + p * kPanel,
                         in, idx, count, out + p * kPanel, layer.activation);
  if (p < panels)
    single_remainder<Arch, G - 1>(panels - p, layer.panels.data() + p * panel_stride, panel_stride,
                                  layer.bias.data() + p * kPanel, in, idx, count, out + p * kPanel,
                                  layer.activation);
}

template <class Arch>
void Kernels<Arch>::dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride,
                                float* out, std::size_t out_stride, std::size_t rows) {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  constexpr int REGS = LMM_BATCH_REGS;
  constexpr int PANEL_REGS = static_cast<int>(kPanel) / W;
  static_assert((REGS * W) % kPanel == 0, "a batch tile must cover whole panels");
  constexpr std::uint32_t PANELS_PER_TILE = static_cast<std::uint32_t>(REGS * W) / kPanel;

  const std::uint32_t panels = layer.panel_count();
  std::uint32_t p = 0;
  for (; p + PANELS_PER_TILE <= panels; p += PANELS_PER_TILE)
    batch_columns<Arch, REGS>(layer, p, in, in_stride, out, out_stride, rows);
  for (; p < panels; ++p) batch_columns<Arch, PANEL_REGS>(layer, p, in, in_stride, out, out_stride, rows);
}

}  // namespace lmm::detail
