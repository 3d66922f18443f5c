// int8 dense-layer kernel bodies, generic over an instruction set's dot-product step `Ops`.
// Included only by the per-instruction-set translation units, which define their Ops after
// including this file and end with `template struct KernelsI8<Ops>;`. An Ops derives from
// OpsDefaults<Arch> (below) and adds or overrides:
//   dot(acc, x, w)              acc + the four-way dot products of x's bytes and w's, per lane
//   store_q(V, uint8_t*, bool)  the L int32 lanes saturated to bytes, XOR 0x80 when offset
//   kOffset                     dot takes unsigned inputs: signed ones are stored as q + 128 and
//                               128 * sum(w) is subtracted after (inputs after a ReLU are stored
//                               as they are)
//   kAccumulators, kBatchRows, kBatchRegs  the register tiling, when the defaults do not fit
//   NonNegative                 optional: an Ops (derived from this one) whose dot is exact for
//                               inputs in [0, kInt8Max] only (after a ReLU), taken for such layers
// Every float operation matches kernels/int8_rules.h exactly (a product, then a sum, no fused
// multiply-add), so all paths give bit-identical results.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include <xsimd/xsimd.hpp>

#include "kernels/int8_rules.h"
#include "kernels/kernels.h"

namespace lmm::detail {
namespace {

// What every Ops shares: the int32 register of Arch, its loads and broadcasts (through xsimd),
// signed inputs, and the default register tiling.
template <class A>
struct OpsDefaults {
  using Arch = A;  // the float epilogue's xsimd architecture
  using V = typename xsimd::batch<std::int32_t, Arch>::register_type;
  static constexpr std::uint32_t L = static_cast<std::uint32_t>(xsimd::batch<std::int32_t, Arch>::size);
  static constexpr bool kOffset = false;
  static constexpr int kAccumulators = 8;  // registers of accumulators in the matrix-vector kernel
  static constexpr int kBatchRows = 4;     // rows in the matrix-matrix register tile
  static constexpr int kBatchRegs = 2;     // registers of outputs in the matrix-matrix register tile
  // Panels per packed block; 0: kAccumulators' worth. Blocks narrower than that are read
  // kAccumulators' worth at a time by the matrix-vector kernel (several streams of weights).
  static constexpr int kBlockPanels = 0;

  static V zero() noexcept { return xsimd::batch<std::int32_t, Arch>(0); }
  // One register of packed weights (aligned: the weights are 64-byte aligned, blocks whole registers).
  static V load(const std::int8_t* p) noexcept {
    return xsimd::batch<std::int32_t, Arch>::load_aligned(
        static_cast<const std::int32_t*>(static_cast<const void*>(p)));
  }
  // The kInt8Group (4) input bytes at q in every lane.
  static V broadcast4(const std::uint8_t* q) noexcept {
    static_assert(kInt8Group == sizeof(std::int32_t), "a group of inputs is one int32 lane");
    std::int32_t v;
    std::memcpy(&v, q, sizeof v);
    return xsimd::batch<std::int32_t, Arch>(v);
  }
};

template <class Ops>
inline bool offset_inputs(const PackedDenseI8& layer) noexcept {
  return Ops::kOffset && layer.qmin < 0;
}

// q_i = clamp(rint(v_i * (1 / s)), qmin, qmax), stored as the path's encoding; padding encodes 0.
template <class Ops>
inline void quantise_row(const PackedDenseI8& layer, const float* in, std::uint8_t* q) noexcept {
  using BF = xsimd::batch<float, typename Ops::Arch>;
  constexpr std::uint32_t L = Ops::L;
  const bool offset = offset_inputs<Ops>(layer);
  const BF inv(layer.inverse_input_scale), lo(static_cast<float>(layer.qmin)), hi(static_cast<float>(layer.qmax));
  auto quantise_lanes = [&](const float* v, std::uint8_t* dst) {
    const BF t = BF::load_unaligned(v) * inv;
    const BF r = xsimd::min(xsimd::max(xsimd::nearbyint(t), lo), hi);
    Ops::store_q(static_cast<typename Ops::V>(xsimd::batch_cast<std::int32_t>(r)), dst, offset);
  };
  std::uint32_t i = 0;
  for (; i + L <= layer.inputs; i += L) quantise_lanes(in + i, q + i);
  if (i < layer.inputs_padded) {
    // The tail and the padding in one register, the padding's lanes 0 (which quantises to 0): the
    // same operations as the lanes before (a scalar tail called libm's fminf per value).
    float tail[L] = {};
    std::uint8_t bytes[L];
    std::memcpy(tail, in + i, (layer.inputs - i) * sizeof(float));
    quantise_lanes(tail, bytes);
    std::memcpy(q + i, bytes, layer.inputs_padded - i);
  }
}

template <class Ops>
inline void epilogue(const PackedDenseI8& layer, typename Ops::V acc, std::uint32_t o, float* out) noexcept {
  using BF = xsimd::batch<float, typename Ops::Arch>;
  using BI = xsimd::batch<std::int32_t, typename Ops::Arch>;
  BI a(acc);
  if (offset_inputs<Ops>(layer)) a = a - (BI::load_aligned(layer.weight_sums.data() + o) << kUnsignedOffsetShift);
  BF f = xsimd::batch_cast<float>(a);
  f = f * BF::load_aligned(layer.scale.data() + o);
  f = f + BF::load_aligned(layer.bias.data() + o);
  if (layer.activation == Activation::ReLU) f = xsimd::max(f, BF(0.0f));
  if (!layer.output_std.empty()) {  // the network's last layer (never an ELU one)
    f = f * BF::load_aligned(layer.output_std.data() + o);
    f = f + BF::load_aligned(layer.output_mean.data() + o);
  }
  f.store_unaligned(out + o);
  if (layer.activation == Activation::ELU) {
    // exp must be libm's, bit for bit with the reference: scalar, and rare (compressors).
    for (std::uint32_t k = 0; k < Ops::L; ++k) {
      const float v = out[o + k];
      out[o + k] = v > 0.0f ? v : std::exp(v) - 1.0f;
    }
  }
}

// Unlike the float kernels, int8 multiplies every input: a zero must come in a group of four
// to be skipped, which after a ReLU is rare enough that the bookkeeping cost more than it saved
// (measured: 2.4 us against 2.1 us dense for the 59 -> 512 -> 338 network on AVX-512 VNNI).
template <class Ops, int K>
inline void single_block_i8(const PackedDenseI8& layer, std::uint32_t b, const std::uint8_t* q, float* out) noexcept {
  constexpr std::size_t reg_bytes = std::size_t(Ops::L) * kInt8Group;
  const std::size_t row = std::size_t(K) * reg_bytes;
  const std::int8_t* block = layer.block(b);
  // A narrow block (a layer's last) would be one chain of dot products per register, waiting on
  // each one's latency: S chains over alternate groups, summed at the end (integer sums: exact).
  constexpr int S = Ops::kAccumulators / K >= 4 ? 4 : (Ops::kAccumulators / K >= 2 ? 2 : 1);
  typename Ops::V acc[S][K];
  for (int s = 0; s < S; ++s)
    for (int k = 0; k < K; ++k) acc[s][k] = Ops::zero();
  // The rows are read in order: the hardware prefetchers keep up (software prefetch measured slower).
  const std::uint32_t groups = layer.groups();
  std::uint32_t g = 0;
  for (; g + S <= groups; g += S) {
    for (int s = 0; s < S; ++s) {
      const typename Ops::V x = Ops::broadcast4(q + std::size_t{kInt8Group} * (g + s));
      const std::int8_t* w = block + (g + s) * row;
      for (int k = 0; k < K; ++k) acc[s][k] = Ops::dot(acc[s][k], x, Ops::load(w + k * reg_bytes));
    }
  }
  for (; g < groups; ++g) {
    const typename Ops::V x = Ops::broadcast4(q + std::size_t{kInt8Group} * g);
    const std::int8_t* w = block + g * row;
    for (int k = 0; k < K; ++k) acc[0][k] = Ops::dot(acc[0][k], x, Ops::load(w + k * reg_bytes));
  }
  using BI = xsimd::batch<std::int32_t, typename Ops::Arch>;
  const std::uint32_t first = b * layer.block_panels * kPanel;
  for (int k = 0; k < K; ++k) {
    BI sum(acc[0][k]);
    for (int s = 1; s < S; ++s) sum = sum + BI(acc[s][k]);
    epilogue<Ops>(layer, static_cast<typename Ops::V>(sum), first + static_cast<std::uint32_t>(k) * Ops::L, out);
  }
}

// NB consecutive whole blocks of K registers each at once: NB * K accumulators, NB streams of
// weights (blocks narrower than the accumulators, so that the batch tiles read theirs whole).
template <class Ops, int NB, int K>
inline void single_blocks_i8(const PackedDenseI8& layer, std::uint32_t b, const std::uint8_t* q, float* out) noexcept {
  constexpr std::size_t reg_bytes = std::size_t(Ops::L) * kInt8Group;
  const std::size_t row = std::size_t(K) * reg_bytes;
  const std::int8_t* blocks[NB];
  for (int j = 0; j < NB; ++j) blocks[j] = layer.block(b + static_cast<std::uint32_t>(j));
  typename Ops::V acc[NB][K];
  for (int j = 0; j < NB; ++j)
    for (int k = 0; k < K; ++k) acc[j][k] = Ops::zero();
  const std::uint32_t groups = layer.groups();
  for (std::uint32_t g = 0; g < groups; ++g) {
    const typename Ops::V x = Ops::broadcast4(q + std::size_t{kInt8Group} * g);
    for (int j = 0; j < NB; ++j)
      for (int k = 0; k < K; ++k) acc[j][k] = Ops::dot(acc[j][k], x, Ops::load(blocks[j] + g * row + k * reg_bytes));
  }
  for (int j = 0; j < NB; ++j) {
    const std::uint32_t first = (b + static_cast<std::uint32_t>(j)) * layer.block_panels * kPanel;
    for (int k = 0; k < K; ++k) epilogue<Ops>(layer, acc[j][k], first + static_cast<std::uint32_t>(k) * Ops::L, out);
  }
}

// single_blocks_i8 with NB = n (at most NB) chosen at run time.
template <class Ops, int NB, int K>
inline void single_blocks_i8_any(std::uint32_t n, const PackedDenseI8& layer, std::uint32_t b, const std::uint8_t* q,
                                 float* out) noexcept {
  if constexpr (NB > 0) {
    if (n == NB) {
      single_blocks_i8<Ops, NB, K>(layer, b, q, out);
    } else {
      single_blocks_i8_any<Ops, NB - 1, K>(n, layer, b, q, out);
    }
  }
}

template <class Ops, int K>
inline void single_block_i8_any(int regs, const PackedDenseI8& layer, std::uint32_t b, const std::uint8_t* q,
                                float* out) noexcept {
  if constexpr (K > 0) {
    if (regs == K) {
      single_block_i8<Ops, K>(layer, b, q, out);
    } else {
      single_block_i8_any<Ops, K - 1>(regs, layer, b, q, out);
    }
  }
}

template <class Ops, int ROWS, int REGS>
inline void batch_tile_i8(const PackedDenseI8& layer, std::uint32_t b, std::uint32_t column, const std::uint8_t* q,
                          std::size_t q_stride, float* out, std::size_t out_stride) noexcept {
  constexpr std::size_t reg_bytes = std::size_t(Ops::L) * kInt8Group;
  const std::size_t row = std::size_t(layer.block_width(b)) * kInt8Group;
  const std::int8_t* block = layer.block(b) + std::size_t(column) * kInt8Group;
  typename Ops::V acc[ROWS][REGS];
  for (int r = 0; r < ROWS; ++r)
    for (int c = 0; c < REGS; ++c) acc[r][c] = Ops::zero();
  for (std::uint32_t g = 0; g < layer.groups(); ++g) {
    typename Ops::V w[REGS];
    for (int c = 0; c < REGS; ++c) w[c] = Ops::load(block + g * row + c * reg_bytes);
    for (int r = 0; r < ROWS; ++r) {
      const typename Ops::V x = Ops::broadcast4(q + r * q_stride + std::size_t{kInt8Group} * g);
      for (int c = 0; c < REGS; ++c) acc[r][c] = Ops::dot(acc[r][c], x, w[c]);
    }
  }
  const std::uint32_t first = b * layer.block_panels * kPanel + column;
  for (int r = 0; r < ROWS; ++r)
    for (int c = 0; c < REGS; ++c)
      epilogue<Ops>(layer, acc[r][c], first + static_cast<std::uint32_t>(c) * Ops::L, out + r * out_stride);
}

template <class Ops, int ROWS, int REGS>
inline void batch_rows_i8(std::size_t left, const PackedDenseI8& layer, std::uint32_t b, std::uint32_t column,
                          const std::uint8_t* q, std::size_t q_stride, float* out, std::size_t out_stride) noexcept {
  if constexpr (ROWS > 0) {
    if (left == ROWS) {
      batch_tile_i8<Ops, ROWS, REGS>(layer, b, column, q, q_stride, out, out_stride);
    } else {
      batch_rows_i8<Ops, ROWS - 1, REGS>(left, layer, b, column, q, q_stride, out, out_stride);
    }
  }
}

template <class Ops, int REGS>
inline void batch_columns_i8(const PackedDenseI8& layer, std::uint32_t b, std::uint32_t column, const std::uint8_t* q,
                             std::size_t q_stride, float* out, std::size_t out_stride, std::size_t rows) noexcept {
  constexpr int ROWS = Ops::kBatchRows;
  std::size_t r = 0;
  for (; r + ROWS <= rows; r += ROWS)
    batch_tile_i8<Ops, ROWS, REGS>(layer, b, column, q + r * q_stride, q_stride, out + r * out_stride, out_stride);
  if (r < rows)
    batch_rows_i8<Ops, ROWS - 1, REGS>(rows - r, layer, b, column, q + r * q_stride, q_stride, out + r * out_stride,
                                       out_stride);
}

// batch_columns_i8 with REGS = regs (a multiple of the panel's registers, at most K) chosen at run time.
template <class Ops, int K>
inline void batch_columns_i8_any(int regs, const PackedDenseI8& layer, std::uint32_t b, std::uint32_t column,
                                 const std::uint8_t* q, std::size_t q_stride, float* out, std::size_t out_stride,
                                 std::size_t rows) noexcept {
  constexpr int PANEL_REGS = static_cast<int>(kPanel / Ops::L);
  if constexpr (K >= PANEL_REGS) {
    if (regs == K) {
      batch_columns_i8<Ops, K>(layer, b, column, q, q_stride, out, out_stride, rows);
    } else {
      batch_columns_i8_any<Ops, K - PANEL_REGS>(regs, layer, b, column, q, q_stride, out, out_stride, rows);
    }
  }
}

}  // namespace

template <class Ops>
constexpr int block_panels_of() noexcept {
  constexpr int accumulator_panels = Ops::kAccumulators / static_cast<int>(kPanel / Ops::L);
  return Ops::kBlockPanels > 0 ? Ops::kBlockPanels : (accumulator_panels > 0 ? accumulator_panels : 1);
}

template <class Ops>
const std::uint32_t KernelsI8<Ops>::block_panels = static_cast<std::uint32_t>(block_panels_of<Ops>());

namespace {

template <class Ops>
void dense_single_i8(const PackedDenseI8& layer, const float* in, float* out, std::uint8_t* q) noexcept {
  constexpr int PANEL_REGS = static_cast<int>(kPanel / Ops::L);
  constexpr int K = block_panels_of<Ops>() * PANEL_REGS;  // registers of a whole block
  constexpr int NB = Ops::kAccumulators / K > 0 ? Ops::kAccumulators / K : 1;
  quantise_row<Ops>(layer, in, q);
  const std::uint32_t blocks = layer.block_count();
  const std::uint32_t whole = layer.block_width(blocks - 1) == std::uint32_t(K) * Ops::L ? blocks : blocks - 1;
  std::uint32_t b = 0;
  for (; b + NB <= whole; b += NB) single_blocks_i8<Ops, NB, K>(layer, b, q, out);
  if (b < whole) {
    single_blocks_i8_any<Ops, NB - 1, K>(whole - b, layer, b, q, out);
    b = whole;
  }
  if (b < blocks) single_block_i8_any<Ops, K - 1>(static_cast<int>(layer.block_width(b) / Ops::L), layer, b, q, out);
}

template <class Ops>
void dense_batch_i8(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                    std::size_t out_stride, std::size_t rows, std::uint8_t* q) noexcept {
  constexpr int REGS = Ops::kBatchRegs;
  constexpr int PANEL_REGS = static_cast<int>(kPanel / Ops::L);
  static_assert((REGS * Ops::L) % kPanel == 0, "a batch tile must cover whole panels");
  constexpr std::uint32_t TILE = static_cast<std::uint32_t>(REGS) * Ops::L;
  const std::size_t q_stride = layer.inputs_padded;
  for (std::size_t r = 0; r < rows; ++r) quantise_row<Ops>(layer, in + r * in_stride, q + r * q_stride);
  for (std::uint32_t b = 0; b < layer.block_count(); ++b) {
    const std::uint32_t width = layer.block_width(b);
    std::uint32_t c = 0;
    for (; c + TILE <= width; c += TILE) batch_columns_i8<Ops, REGS>(layer, b, c, q, q_stride, out, out_stride, rows);
    // The block's last panels in one narrower tile (one panel at a time would broadcast each
    // input for a single register of products).
    if (c < width)
      batch_columns_i8_any<Ops, REGS - PANEL_REGS>(static_cast<int>((width - c) / Ops::L), layer, b, c, q, q_stride,
                                                   out, out_stride, rows);
  }
}

// Ops::NonNegative where the path has one, else Ops.
template <class Ops, class = void>
struct NonNegativeOf {
  using type = Ops;
};
template <class Ops>
struct NonNegativeOf<Ops, std::void_t<typename Ops::NonNegative>> {
  using type = typename Ops::NonNegative;
  // It streams the weights as packed for Ops.
  static_assert(block_panels_of<type>() == block_panels_of<Ops>(), "NonNegative must keep its Ops' layout");
};

}  // namespace

template <class Ops>
void KernelsI8<Ops>::dense_single(const PackedDenseI8& layer, const float* in, float* out, std::uint8_t* q) {
  using N = typename NonNegativeOf<Ops>::type;
  if constexpr (!std::is_same_v<N, Ops>) {
    if (layer.qmin >= 0) return dense_single_i8<N>(layer, in, out, q);
  }
  dense_single_i8<Ops>(layer, in, out, q);
}

template <class Ops>
void KernelsI8<Ops>::dense_batch(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                                 std::size_t out_stride, std::size_t rows, std::uint8_t* q) {
  using N = typename NonNegativeOf<Ops>::type;
  if constexpr (!std::is_same_v<N, Ops>) {
    if (layer.qmin >= 0) return dense_batch_i8<N>(layer, in, in_stride, out, out_stride, rows, q);
  }
  dense_batch_i8<Ops>(layer, in, in_stride, out, out_stride, rows, q);
}

}  // namespace lmm::detail
