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

inline bool half_is_finite(std::uint16_t h) noexcept { return ((h >> 10) & 0x1Fu) != 0x1Fu; }

}  // namespace lmm::detail
