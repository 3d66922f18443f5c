// The matching search's block distances (kernels.h, BlockDistances*Fn) as plain C++ loops over
// the 16 lanes of a block: the scalar path's (the SIMD paths use search_simd_impl.hpp: GCC 12
// vectorises these loops across dimensions, with transposes, which is slower). Every path does
// the same IEEE operations in the same order per lane (the library builds with
// -ffp-contract=off, so no multiply-add is fused), hence bit-identical distances.
// In an anonymous namespace: TUs built with different instruction sets must never share an
// inline function (see kernels_impl.hpp).
#pragma once

#include <cstdint>
#include <cstring>

#include "kernels/kernels.h"

namespace lmm::detail {
namespace {

// The search index's half bits -> float. The index stores no subnormal, infinite or NaN half
// (lib/matching/search.cpp flushes |v| < 2^-14 to zero and saturates), so a half is zero or
// normal: its magnitude bits shifted into a float's place are a normal float 2^-112 times the
// value, and the product by 2^112 is exact. Integer operations and one product, no branch: the
// loops vectorise, and no subnormal float appears (armv7 NEON would flush it).
inline float search_half_to_float(std::uint16_t h) noexcept {
  const std::uint32_t bits = ((std::uint32_t(h) & 0x7FFFu) << 13) | ((std::uint32_t(h) & 0x8000u) << 16);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f * 0x1p112f;
}

struct SearchLoadF32 {
  static float load(float v) noexcept { return v; }
};
struct SearchLoadF16 {
  static float load(std::uint16_t v) noexcept { return search_half_to_float(v); }
};
struct SearchLoadI8 {
  static float load(std::int8_t v) noexcept { return static_cast<float>(v); }
};

template <class Load, class T>
inline void block_distances(const T* block, std::uint32_t dims, const float* target, const float* weight,
                            float* out16) noexcept {
  float acc[kSearchLanes];
  for (std::uint32_t l = 0; l < kSearchLanes; ++l) acc[l] = 0.0f;
  for (std::uint32_t d = 0; d < dims; ++d) {
    const T* row = block + std::size_t(d) * kSearchLanes;
    const float t = target[d], w = weight[d];
    for (std::uint32_t l = 0; l < kSearchLanes; ++l) {
      const float diff = Load::load(row[l]) - t;
      acc[l] = acc[l] + w * (diff * diff);
    }
  }
  for (std::uint32_t l = 0; l < kSearchLanes; ++l) out16[l] = acc[l];
}

inline void box_bounds_scalar(const float* box, std::uint32_t dims, const float* target, const float* weight,
                              float* out16) noexcept {
  float acc[kSearchLanes];
  for (std::uint32_t l = 0; l < kSearchLanes; ++l) acc[l] = 0.0f;
  for (std::uint32_t d = 0; d < dims; ++d) {
    const float* lo = box + std::size_t(d) * 2 * kSearchLanes;
    const float* hi = lo + kSearchLanes;
    const float t = target[d], w = weight[d];
    for (std::uint32_t l = 0; l < kSearchLanes; ++l) {
      const float below = lo[l] - t, above = t - hi[l];
      const float m = below > above ? below : above;
      const float gap = m > 0.0f ? m : 0.0f;
      acc[l] = acc[l] + w * (gap * gap);
    }
  }
  for (std::uint32_t l = 0; l < kSearchLanes; ++l) out16[l] = acc[l];
}

// The scalar path's search entries (make_set's S).
struct SearchKernels {
  static void block_distances_f32(const float* block, std::uint32_t dims, const float* target, const float* weight,
                                  float* out16) {
    block_distances<SearchLoadF32>(block, dims, target, weight, out16);
  }
  static void block_distances_f16(const std::uint16_t* block, std::uint32_t dims, const float* target,
                                  const float* weight, float* out16) {
    block_distances<SearchLoadF16>(block, dims, target, weight, out16);
  }
  static void block_distances_i8(const std::int8_t* block, std::uint32_t dims, const float* target, const float* weight,
                                 float* out16) {
    block_distances<SearchLoadI8>(block, dims, target, weight, out16);
  }
  static void box_bounds(const float* box, std::uint32_t dims, const float* target, const float* weight, float* out16) {
    box_bounds_scalar(box, dims, target, weight, out16);
  }
};

}  // namespace
}  // namespace lmm::detail
