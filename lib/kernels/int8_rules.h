// The format's integer arithmetic, written once. The reference evaluator (format/reference.cpp),
// the loader (format/pack.cpp, format/validate.cpp), the scalar kernels and the scalar tails of the
// SIMD kernels call these; the SIMD bodies (kernels_i8_impl.hpp) do the same steps, in the same
// order, on registers. Every float operation is rounded to float32 on its own (the library
// builds with -ffp-contract=off): a product, then a sum, never a fused multiply-add.
//
//   s_in_inv = 1 / s_in                                      (one float32 division)
//   q        = clamp(rint(v * s_in_inv), qmin, qmax)         (round half to even)
//   acc      = sum_i q_i * w_oi                              (exact in int32)
//   out      = float(acc) * (s_w[o] * s_in) + bias[o]        (a product, then a sum)
#pragma once

#include <cmath>
#include <cstdint>

namespace lmm::detail {

// int8 weights and activations are symmetric: in [-kInt8Max, kInt8Max]; -128 is refused, so that
// |q| fits the unsigned operand of the maddubs instructions.
constexpr int kInt8Max = 127;
// The dot-product instructions that take unsigned inputs (VNNI) see q + kUnsignedOffset and
// subtract kUnsignedOffset * sum(w) after: kUnsignedOffset == 1 << kUnsignedOffsetShift.
constexpr int kUnsignedOffset = 128;
constexpr int kUnsignedOffsetShift = 7;
static_assert(kUnsignedOffset == 1 << kUnsignedOffsetShift, "the offset is a shift");
// Inputs go into the integer product in groups of this many (the dot-product instructions' width).
constexpr std::uint32_t kInt8Group = 4;
// int4 database values: two's complement nibbles in [kInt4Min, kInt4Max], two to a byte, the even
// column in the low nibble.
constexpr int kInt4Min = -8, kInt4Max = 7;

// In an anonymous namespace: the SIMD translation units, each built with its own instruction set,
// must never share a copy of these (the linker could hand an AVX-512 one to the scalar path).
namespace {

// 1 / s_in, the factor activations are multiplied by before rounding.
inline float inverse_scale(float scale) noexcept { return 1.0f / scale; }

// clamp(rint(v * inverse), qmin, qmax) as a float holding an integer (NaN gives qmin).
inline float quantise(float v, float inverse, int qmin, int qmax) noexcept {
  const float r = std::nearbyint(v * inverse);
  return std::fmin(std::fmax(r, static_cast<float>(qmin)), static_cast<float>(qmax));
}

// The scale an output's integer sum is multiplied by: s_w[o] * s_in.
inline float combined_scale(float weight_scale, float input_scale) noexcept { return weight_scale * input_scale; }

// float(acc) * scale + bias: a product, then a sum.
inline float dequantise(std::int32_t acc, float scale, float bias) noexcept {
  const float scaled = static_cast<float>(acc) * scale;
  return scaled + bias;
}

// A network output in its own units: v * std + mean, a product and then a sum (the format's output
// de-normalisation; the int8 kernels apply it in the last layer's epilogue).
inline float denormalise(float v, float std, float mean) noexcept {
  const float scaled = v * std;
  return scaled + mean;
}

// ELU in float32: v above 0, else exp(v) - 1 with libm's exp (the reference's, bit for bit).
inline float elu(float v) noexcept { return v > 0.0f ? v : std::exp(v) - 1.0f; }

// Column c of a row of packed int4 values.
inline int int4_at(const std::uint8_t* row, std::uint32_t c) noexcept {
  const int nibble = (c & 1) ? (row[c / 2] >> 4) : (row[c / 2] & 0xF);
  return nibble > kInt4Max ? nibble - 16 : nibble;
}

}  // namespace

}  // namespace lmm::detail
