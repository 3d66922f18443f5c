// IEEE 754 binary16 <-> float32, exact for every half value (database rows stored as float16).
#pragma once

#include <cstdint>
#include <cstring>

namespace lmm::detail {

inline float half_to_float(std::uint16_t h) noexcept {
  const std::uint32_t sign = (std::uint32_t(h) & 0x8000u) << 16;
  std::uint32_t exponent = (h >> 10) & 0x1Fu;
  std::uint32_t mantissa = h & 0x3FFu;
  std::uint32_t bits;
  if (exponent == 0x1F) {
    bits = sign | 0x7F800000u | (mantissa << 13);
  } else if (exponent != 0) {
    bits = sign | ((exponent + 112) << 23) | (mantissa << 13);
  } else if (mantissa == 0) {
    bits = sign;
  } else {
    // Subnormal half: normalise into a float32 normal.
    exponent = 113;
    while ((mantissa & 0x400u) == 0) {
      mantissa <<= 1;
      --exponent;
    }
    bits = sign | (exponent << 23) | ((mantissa & 0x3FFu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// float32 -> the search index's float16 (lib/matching/search.cpp): the nearest IEEE half, ties
// to even, saturated to +-65504 (never infinite), with magnitudes below 2^-14, the smallest
// normal half, stored as zero (so that no subnormal half is stored: the search kernels convert
// normal halves only). NaN is not expected (the database is finite) and gives the largest half.
inline std::uint16_t float_to_half_search(float f) noexcept {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  const std::uint16_t sign = static_cast<std::uint16_t>((bits >> 16) & 0x8000u);
  const std::uint32_t abs = bits & 0x7FFFFFFFu;
  if (abs >= 0x477FF000u) return static_cast<std::uint16_t>(sign | 0x7BFFu);  // rounds to 65520 or more
  if (abs < 0x38800000u) return sign;                                         // below 2^-14
  // Rebias the exponent, keep 10 mantissa bits, round to nearest even (a carry into the exponent
  // is the right answer).
  const std::uint32_t rebased = abs - ((127u - 15u) << 23);
  const std::uint32_t kept = rebased >> 13, rest = rebased & 0x1FFFu;
  const std::uint32_t rounded = kept + ((rest > 0x1000u || (rest == 0x1000u && (kept & 1u))) ? 1u : 0u);
  return static_cast<std::uint16_t>(sign | rounded);
}

inline bool half_is_finite(std::uint16_t h) noexcept { return ((h >> 10) & 0x1Fu) != 0x1Fu; }

}  // namespace lmm::detail
