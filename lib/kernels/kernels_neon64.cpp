// aarch64 Advanced SIMD kernels, the NEON path on aarch64 (kernels_neon.cpp builds it on armv7):
// float, and int8 without the dot-product extension (widening multiplies vmull_s8, pairwise
// adds to int32).
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <arm_neon.h>

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::neon64> : FloatTuningDefaults {
  static constexpr int kBatchRows = 6;
};

struct OpsNeon64 : OpsDefaults<xsimd::neon64> {
  static constexpr int kBatchRegs = 4;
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

const KernelSet& kernel_set_NEON() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::neon64>, KernelsI8<OpsNeon64>, SearchKernelsSimd<xsimd::neon64>>(KernelPath::NEON);
  return set;
}

}  // namespace lmm::detail
