// The micro runtime's integer dot products: the int8 weights of one output row against the
// layer's quantised inputs, exact in int32 (the format's acc = sum_i q_i w_oi). Two kernels:
//   scalar: one multiply-accumulate per input;
//   dsp:    CMSIS-NN's scheme for the Armv7E-M DSP extension. Four weight bytes are read as one
//           word and widened by SXTB16 into the pairs (w0, w2) and (w1, w3) (the second after a
//           rotation by 8); the inputs are stored once per layer as 16-bit values in the matching
//           order (q0, q2, q1, q3), so that two SMLADs (two 16 x 16 multiply-accumulates each)
//           take four inputs. Two output rows share every input load.
// On a target without the DSP instructions, the dsp kernel runs the same steps in portable code,
// so that the host tests check its arithmetic too; the products and sums are the same integers
// either way.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#if defined(__ARM_FEATURE_DSP)
#include <arm_acle.h>
#endif

namespace lmm::micro::impl {

#if defined(__ARM_FEATURE_DSP)
inline constexpr bool kTargetHasDsp = true;
#else
inline constexpr bool kTargetHasDsp = false;
#endif

// The 16-bit inputs of an int8 layer, padded to a whole group of 4 (the dsp kernel's order).
inline std::size_t padded_inputs(std::size_t inputs) noexcept { return (inputs + 3) / 4 * 4; }

// Where input i of a layer is stored for the dsp kernel: lane {0, 2, 1, 3}[i % 4] of its group.
inline std::size_t interleaved_index(std::size_t i) noexcept {
  static constexpr std::uint8_t kLane[4] = {0, 2, 1, 3};
  return (i & ~std::size_t(3)) | kLane[i & 3];
}

// One output row against the inputs in their own order.
inline std::int32_t dot_scalar(const std::int8_t* w, const std::int16_t* q, std::size_t inputs) noexcept {
  std::int32_t acc = 0;
  for (std::size_t i = 0; i < inputs; ++i) acc += std::int32_t(w[i]) * q[i];
  return acc;
}

#if defined(__ARM_FEATURE_DSP)
inline std::uint32_t sxtb16(std::uint32_t v) noexcept { return static_cast<std::uint32_t>(__sxtb16(v)); }
// SXTB16 of v rotated right by 8 (bytes 1 and 3), in one instruction: ACLE has no rotating form.
inline std::uint32_t sxtb16_ror8(std::uint32_t v) noexcept {
  std::uint32_t r;
  __asm("sxtb16 %0, %1, ror #8" : "=r"(r) : "r"(v));
  return r;
}
inline std::int32_t smlad(std::uint32_t a, std::uint32_t b, std::int32_t acc) noexcept {
  return __smlad(static_cast<int16x2_t>(a), static_cast<int16x2_t>(b), acc);
}
#else
// SXTB16: bytes 0 and 2 of v, sign-extended into the low and high halfwords.
inline std::uint32_t sxtb16(std::uint32_t v) noexcept {
  const auto lo = static_cast<std::uint16_t>(static_cast<std::int16_t>(static_cast<std::int8_t>(v & 0xFFu)));
  const auto hi = static_cast<std::uint16_t>(static_cast<std::int16_t>(static_cast<std::int8_t>((v >> 16) & 0xFFu)));
  return std::uint32_t(lo) | std::uint32_t(hi) << 16;
}
// SMLAD: acc + a.lo * b.lo + a.hi * b.hi, halfwords signed (wrapping as the instruction does;
// the format's sums never come near it, lib/format/bounds.h).
inline std::int32_t smlad(std::uint32_t a, std::uint32_t b, std::int32_t acc) noexcept {
  const auto lo = [](std::uint32_t v) { return std::int32_t(static_cast<std::int16_t>(v & 0xFFFFu)); };
  const auto hi = [](std::uint32_t v) { return std::int32_t(static_cast<std::int16_t>(v >> 16)); };
  const std::uint32_t sum = static_cast<std::uint32_t>(acc) + static_cast<std::uint32_t>(lo(a) * lo(b)) +
                            static_cast<std::uint32_t>(hi(a) * hi(b));
  return static_cast<std::int32_t>(sum);
}
inline std::uint32_t sxtb16_ror8(std::uint32_t v) noexcept { return sxtb16((v >> 8) | (v << 24)); }
#endif

inline std::uint32_t load_word(const void* p) noexcept {
  std::uint32_t v;
  std::memcpy(&v, p, 4);  // one LDR: Armv7-M reads unaligned words
  return v;
}
// Rows o and o + 1 of the weights (row stride `inputs`) against q, into acc[0] and acc[1].
inline void dot2_dsp(const std::int8_t* w0, const std::int8_t* w1, const std::int16_t* q, std::size_t inputs,
                     std::int32_t* acc) noexcept {
  std::int32_t a0 = 0, a1 = 0;
  const std::size_t whole = inputs & ~std::size_t(3);
  const std::int8_t* const end0 = w0 + whole;
  const std::int8_t* p0 = w0;
  const std::int8_t* p1 = w1;
  const std::int16_t* pq = q;
  while (p0 != end0) {
    const std::uint32_t q02 = load_word(pq), q13 = load_word(pq + 2);
    const std::uint32_t u = load_word(p0), v = load_word(p1);
    a0 = smlad(sxtb16(u), q02, a0);
    a0 = smlad(sxtb16_ror8(u), q13, a0);
    a1 = smlad(sxtb16(v), q02, a1);
    a1 = smlad(sxtb16_ror8(v), q13, a1);
    p0 += 4;
    p1 += 4;
    pq += 4;
  }
  for (std::size_t i = whole; i < inputs; ++i) {  // the last 1 to 3 inputs, at their lanes of the padded group
    const std::int32_t x = q[interleaved_index(i)];
    a0 += std::int32_t(w0[i]) * x;
    a1 += std::int32_t(w1[i]) * x;
  }
  acc[0] = a0;
  acc[1] = a1;
}

}  // namespace lmm::micro::impl
