// aarch64 Advanced SIMD kernels: float, and int8 without the dot-product extension (widening
// multiplies vmull_s8, pairwise adds to int32).
#ifndef LMM_SINGLE_ACCUMULATORS
#define LMM_SINGLE_ACCUMULATORS 8
#endif
#ifndef LMM_BATCH_ROWS
#define LMM_BATCH_ROWS 6
#endif
#ifndef LMM_BATCH_REGS
#define LMM_BATCH_REGS 4
#endif
#ifndef LMM_PREFETCH_ROWS
#define LMM_PREFETCH_ROWS 4
#endif
#include "kernels/kernels_impl.hpp"
#define LMM_I8_BATCH_REGS 4
#include "kernels/kernels_i8_impl.hpp"

#include <arm_neon.h>

namespace lmm::detail {

struct OpsNeon64 {
  using Arch = xsimd::neon64;
  using V = int32x4_t;
  static constexpr std::uint32_t L = 4;
  static constexpr bool kOffset = false;
  static V zero() noexcept { return vdupq_n_s32(0); }
  static V load(const std::int8_t* p) noexcept { return vreinterpretq_s32_s8(vld1q_s8(p)); }
  static V broadcast4(const std::uint8_t* q) noexcept {
    std::int32_t v;
    std::memcpy(&v, q, 4);
    return vdupq_n_s32(v);
  }
  static V dot(V acc, V x, V w) noexcept {
    const int8x16_t xs = vreinterpretq_s8_s32(x), ws = vreinterpretq_s8_s32(w);
    const int32x4_t lo = vpaddlq_s16(vmull_s8(vget_low_s8(xs), vget_low_s8(ws)));
    const int32x4_t hi = vpaddlq_s16(vmull_s8(vget_high_s8(xs), vget_high_s8(ws)));
    return vaddq_s32(acc, vpaddq_s32(lo, hi));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const int16x4_t h = vqmovn_s32(v);
    const int8x8_t b = vqmovn_s16(vcombine_s16(h, h));
    const std::int32_t word = vget_lane_s32(vreinterpret_s32_s8(b), 0);
    std::memcpy(dst, &word, 4);
  }
};

template struct Kernels<xsimd::neon64>;
template struct KernelsI8<OpsNeon64>;
}  // namespace lmm::detail
