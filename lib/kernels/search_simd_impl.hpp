// The matching search's block distances (kernels.h, BlockDistances*Fn) with explicit xsimd
// registers: 16 / W registers of lanes per dimension, one broadcast of target and weight per
// dimension, the per-lane operations of search_impl.hpp's scalar loops in the same order (diff,
// square, times the weight, add: no fused multiply-add), hence the same bits. Included only by
// the per-instruction-set TUs, each compiled with its own flags (see kernels_impl.hpp).
#pragma once

#include <cstdint>

#include <xsimd/xsimd.hpp>

#include "kernels/kernels.h"
#include "kernels/search_impl.hpp"

namespace lmm::detail {
namespace {

template <class Arch>
struct SearchKernelsSimd {
  using B = xsimd::batch<float, Arch>;
  using U = xsimd::batch<std::uint32_t, Arch>;
  using I = xsimd::batch<std::int32_t, Arch>;
  static constexpr std::uint32_t W = static_cast<std::uint32_t>(B::size);
  static constexpr std::uint32_t R = kSearchLanes / W;
  static_assert(kSearchLanes % W == 0, "a block's 16 lanes must be whole registers");

  template <class Load, class T>
  static void run(const T* block, std::uint32_t dims, const float* target, const float* weight, float* out16) noexcept {
    B acc[R];
    for (std::uint32_t r = 0; r < R; ++r) acc[r] = B(0.0f);
    for (std::uint32_t d = 0; d < dims; ++d) {
      const T* row = block + std::size_t(d) * kSearchLanes;
      const B t(target[d]), w(weight[d]);
      for (std::uint32_t r = 0; r < R; ++r) {
        const B diff = Load::load(row + r * W) - t;
        acc[r] = acc[r] + w * (diff * diff);
      }
    }
    for (std::uint32_t r = 0; r < R; ++r) acc[r].store_unaligned(out16 + std::size_t(r) * W);
  }

  struct LoadF32 {
    static B load(const float* p) noexcept { return B::load_unaligned(p); }
  };
  // search_half_to_float on W lanes.
  struct LoadF16 {
    static B load(const std::uint16_t* p) noexcept {
      const U h = U::load_unaligned(p);  // zero-extending load
      const U bits = ((h & U(0x7FFFu)) << 13) | ((h & U(0x8000u)) << 16);
      return xsimd::bitwise_cast<B>(bits) * B(0x1p112f);
    }
  };
  struct LoadI8 {
    static B load(const std::int8_t* p) noexcept { return xsimd::batch_cast<float>(I::load_unaligned(p)); }
  };

  static void block_distances_f32(const float* block, std::uint32_t dims, const float* target, const float* weight,
                                  float* out16) {
    run<LoadF32>(block, dims, target, weight, out16);
  }
  static void block_distances_f16(const std::uint16_t* block, std::uint32_t dims, const float* target,
                                  const float* weight, float* out16) {
    run<LoadF16>(block, dims, target, weight, out16);
  }
  static void block_distances_i8(const std::int8_t* block, std::uint32_t dims, const float* target, const float* weight,
                                 float* out16) {
    run<LoadI8>(block, dims, target, weight, out16);
  }
  // box_bounds_scalar on registers: max(max(below, above), 0) is the scalar's selects (no NaN
  // reaches here; -0 and +0 square alike).
  static void box_bounds(const float* box, std::uint32_t dims, const float* target, const float* weight, float* out16) {
    B acc[R];
    for (std::uint32_t r = 0; r < R; ++r) acc[r] = B(0.0f);
    for (std::uint32_t d = 0; d < dims; ++d) {
      const float* lo = box + std::size_t(d) * 2 * kSearchLanes;
      const float* hi = lo + kSearchLanes;
      const B t(target[d]), w(weight[d]);
      for (std::uint32_t r = 0; r < R; ++r) {
        const B below = B::load_unaligned(lo + std::size_t(r) * W) - t,
                above = t - B::load_unaligned(hi + std::size_t(r) * W);
        const B gap = xsimd::max(xsimd::max(below, above), B(0.0f));
        acc[r] = acc[r] + w * (gap * gap);
      }
    }
    for (std::uint32_t r = 0; r < R; ++r) acc[r].store_unaligned(out16 + std::size_t(r) * W);
  }
};

}  // namespace
}  // namespace lmm::detail
