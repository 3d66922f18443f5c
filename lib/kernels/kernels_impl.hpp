// Dense-layer kernel bodies, generic over an xsimd architecture. Included only by the
// per-instruction-set translation units (kernels_<isa>.cpp), each compiled with its own flags and
// ending in an explicit instantiation of Kernels<Arch>. Each includer specialises
// FloatTuning<Arch> (below) before that instantiation, deriving from FloatTuningDefaults and
// overriding what differs.
// Helpers sit in an anonymous namespace: TUs built with different instruction sets must never
// share an inline function, or the linker could hand an AVX-512 copy to the SSE2 path.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <xsimd/xsimd.hpp>

#include "kernels/kernels.h"
#include "util/bits.h"

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

namespace lmm::detail {

// The register tiling of the float kernels on one instruction set.
struct FloatTuningDefaults {
  static constexpr int kSingleAccumulators = 8;  // registers of accumulators in the matrix-vector kernel
  static constexpr int kBatchRows = 3;           // rows (characters) in the matrix-matrix register tile
  static constexpr int kBatchRegs = 4;           // registers of outputs in the matrix-matrix register tile
};

// No definition: every path that instantiates Kernels<Arch> says its own.
template <class Arch>
struct FloatTuning;

namespace {

// acc + x * w in one fused instruction. This xsimd's AVX-512 fma is a multiply and an add (two
// instructions, and twice the latency), so AVX-512 calls the intrinsic itself.
template <class B>
inline B madd(const B& x, const B& w, const B& acc) noexcept {
#if defined(__AVX512F__)
  if constexpr (B::size == 16) return B(_mm512_fmadd_ps(x, w, acc));
#endif
  return xsimd::fma(x, w, acc);
}

template <class B>
inline B activate(const B& v, Activation activation) noexcept {
  switch (activation) {
    case Activation::ReLU: return xsimd::max(v, B(0.0f));
    case Activation::ELU: return xsimd::select(v > B(0.0f), v, xsimd::exp(v) - B(1.0f));
    case Activation::None: break;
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
    count += popcount(nz);
    lanes = _mm512_add_epi32(lanes, step);
  }
#elif defined(__AVX2__)
  for (; i + 8 <= n; i += 8) {
    unsigned nz = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(in + i), _mm256_setzero_ps(), _CMP_NEQ_UQ)));
    while (nz) {
      idx[count++] = i + count_trailing_zeros(nz);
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

// One block of the matrix-vector product: K registers of outputs, rows of K * W floats.
template <class Arch, int K>
inline void single_block(const float* block, const float* bias, const float* in, const std::uint32_t* idx,
                         std::uint32_t count, float* out, Activation activation) noexcept {
  using B = xsimd::batch<float, Arch>;
  constexpr std::ptrdiff_t W = B::size;  // pointer offsets k * W in ptrdiff_t
  constexpr std::size_t stride = std::size_t(K) * W;
  B acc[K];
  for (int k = 0; k < K; ++k) acc[k] = B::load_aligned(bias + k * W);
  if (idx != nullptr) {
    // No software prefetch of the rows to come, though they are known: one prefetch per line
    // made AVX-512's single pose 17% slower on Zen 5 (a row is 16 lines), one per row 20%,
    // and no path faster. The skipped rows still cost: bench's experiment/float_layer/<path>/
    // single/.../zeros_random against zeros_last (the same rows read, all first).
    for (std::uint32_t c = 0; c < count; ++c) {
      const std::uint32_t i = idx[c];
      const B x(in[i]);
      const float* w = block + i * stride;
      for (int k = 0; k < K; ++k) acc[k] = madd(x, B::load_aligned(w + k * W), acc[k]);
    }
  } else {
    for (std::uint32_t i = 0; i < count; ++i) {
      const B x(in[i]);
      const float* w = block + i * stride;
      for (int k = 0; k < K; ++k) acc[k] = madd(x, B::load_aligned(w + k * W), acc[k]);
    }
  }
  for (int k = 0; k < K; ++k) activate(acc[k], activation).store_aligned(out + k * W);
}

// The last block may be narrower: dispatch its register count at run time.
template <class Arch, int K>
inline void single_block_any(int regs, const float* block, const float* bias, const float* in, const std::uint32_t* idx,
                             std::uint32_t count, float* out, Activation activation) noexcept {
  if constexpr (K > 0) {
    if (regs == K) {
      single_block<Arch, K>(block, bias, in, idx, count, out, activation);
    } else {
      single_block_any<Arch, K - 1>(regs, block, bias, in, idx, count, out, activation);
    }
  }
}

// One register tile of the matrix-matrix product: ROWS inputs x REGS registers of outputs,
// starting `column` floats into a block whose rows are `stride` floats.
template <class Arch, int ROWS, int REGS>
inline void batch_tile(const float* block, std::size_t stride, const float* bias, std::uint32_t inputs, const float* in,
                       std::size_t in_stride, float* out, std::size_t out_stride, Activation activation) noexcept {
  using B = xsimd::batch<float, Arch>;
  constexpr std::ptrdiff_t W = B::size;  // pointer offsets k * W in ptrdiff_t
  B acc[ROWS][REGS];
  for (int c = 0; c < REGS; ++c) {
    const B b = B::load_aligned(bias + c * W);
    for (int r = 0; r < ROWS; ++r) acc[r][c] = b;
  }
  for (std::uint32_t i = 0; i < inputs; ++i) {
    B w[REGS];
    const float* row = block + std::size_t(i) * stride;
    for (int c = 0; c < REGS; ++c) w[c] = B::load_aligned(row + c * W);
    for (int r = 0; r < ROWS; ++r) {
      const B x(in[r * in_stride + i]);
      for (int c = 0; c < REGS; ++c) acc[r][c] = madd(x, w[c], acc[r][c]);
    }
  }
  for (int r = 0; r < ROWS; ++r)
    for (int c = 0; c < REGS; ++c) activate(acc[r][c], activation).store_unaligned(out + r * out_stride + c * W);
}

template <class Arch, int ROWS, int REGS>
inline void batch_rows_remainder(std::size_t left, const float* block, std::size_t stride, const float* bias,
                                 std::uint32_t inputs, const float* in, std::size_t in_stride, float* out,
                                 std::size_t out_stride, Activation activation) noexcept {
  if constexpr (ROWS > 0) {
    if (left == ROWS) {
      batch_tile<Arch, ROWS, REGS>(block, stride, bias, inputs, in, in_stride, out, out_stride, activation);
    } else {
      batch_rows_remainder<Arch, ROWS - 1, REGS>(left, block, stride, bias, inputs, in, in_stride, out, out_stride,
                                                 activation);
    }
  }
}

// All rows for REGS registers of outputs starting at `column` of block `b`.
template <class Arch, int REGS>
inline void batch_columns(const PackedDense& layer, std::uint32_t b, std::uint32_t column, const float* in,
                          std::size_t in_stride, float* out, std::size_t out_stride, std::size_t rows) noexcept {
  constexpr int ROWS = FloatTuning<Arch>::kBatchRows;
  const std::size_t stride = layer.block_width(b);
  const std::size_t first = std::size_t(b) * layer.block_panels * kPanel + column;
  const float* block = layer.block(b) + column;
  const float* bias = layer.bias.data() + first;
  float* out_cols = out + first;
  std::size_t r = 0;
  for (; r + ROWS <= rows; r += ROWS)
    batch_tile<Arch, ROWS, REGS>(block, stride, bias, layer.inputs, in + r * in_stride, in_stride,
                                 out_cols + r * out_stride, out_stride, layer.activation);
  if (r < rows)
    batch_rows_remainder<Arch, ROWS - 1, REGS>(rows - r, block, stride, bias, layer.inputs, in + r * in_stride,
                                               in_stride, out_cols + r * out_stride, out_stride, layer.activation);
}

}  // namespace

template <class Arch>
const std::uint32_t Kernels<Arch>::block_panels =
    FloatTuning<Arch>::kSingleAccumulators / (kPanel / xsimd::batch<float, Arch>::size) > 0
        ? FloatTuning<Arch>::kSingleAccumulators / (kPanel / xsimd::batch<float, Arch>::size)
        : 1;

template <class Arch>
void Kernels<Arch>::dense_single(const PackedDense& layer, const float* in, float* out, std::uint32_t* nonzero) {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  static_assert(kPanel % W == 0, "a panel must be a whole number of registers");
  constexpr int PANEL_REGS = static_cast<int>(kPanel) / W;
  constexpr int K = FloatTuning<Arch>::kSingleAccumulators / PANEL_REGS * PANEL_REGS;  // registers per full block

  const std::uint32_t* idx = nullptr;
  std::uint32_t count = layer.inputs;
  if (layer.skip_zero_inputs) {
    count = compact_nonzero(in, layer.inputs, nonzero);
    idx = nonzero;
  }
  const std::uint32_t blocks = layer.block_count();
  for (std::uint32_t b = 0; b < blocks; ++b) {
    const std::uint32_t first = b * layer.block_panels * kPanel;
    const int regs = static_cast<int>(layer.block_width(b)) / W;
    if (regs == K) {
      single_block<Arch, K>(layer.block(b), layer.bias.data() + first, in, idx, count, out + first, layer.activation);
    } else {
      single_block_any<Arch, K - 1>(regs, layer.block(b), layer.bias.data() + first, in, idx, count, out + first,
                                    layer.activation);
    }
  }
}

// The exponent bits of every value, compared in registers: all ones is NaN or infinite.
template <class Arch>
bool Kernels<Arch>::all_finite(const float* v, std::size_t n) {
  using BI = xsimd::batch<std::int32_t, Arch>;
  constexpr std::size_t L = BI::size;
  const BI exponent(0x7f800000);
  auto bad = BI(0) != BI(0);
  std::size_t i = 0;
  for (; i + L <= n; i += L) {
    const BI bits = BI::load_unaligned(static_cast<const std::int32_t*>(static_cast<const void*>(v + i)));
    bad = bad | ((bits & exponent) == exponent);
  }
  if (xsimd::any(bad)) return false;
  for (; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

template <class Arch>
void Kernels<Arch>::dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride, float* out,
                                std::size_t out_stride, std::size_t rows) {
  using B = xsimd::batch<float, Arch>;
  constexpr int W = static_cast<int>(B::size);
  constexpr int REGS = FloatTuning<Arch>::kBatchRegs;
  constexpr int PANEL_REGS = static_cast<int>(kPanel) / W;
  static_assert((REGS * W) % kPanel == 0, "a batch tile must cover whole panels");
  constexpr std::uint32_t TILE = static_cast<std::uint32_t>(REGS * W);

  for (std::uint32_t b = 0; b < layer.block_count(); ++b) {
    const std::uint32_t width = layer.block_width(b);
    std::uint32_t c = 0;
    for (; c + TILE <= width; c += TILE) batch_columns<Arch, REGS>(layer, b, c, in, in_stride, out, out_stride, rows);
    for (; c < width; c += kPanel) batch_columns<Arch, PANEL_REGS>(layer, b, c, in, in_stride, out, out_stride, rows);
  }
}

}  // namespace lmm::detail
