// armv7 NEON kernels: float, and int8 with widening multiplies (no pairwise add across
// registers on armv7: the halves are added with vpadd_s32). On aarch64 kernels_neon64.cpp builds
// the same path.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <arm_neon.h>

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::neon> : FloatTuningDefaults {};

struct OpsNeon : OpsDefaults<xsimd::neon> {
  static constexpr int kBatchRegs = 4;
  static V dot(V acc, V x, V w) noexcept {
    const int8x16_t xs = vreinterpretq_s8_s32(x), ws = vreinterpretq_s8_s32(w);
    const int32x4_t lo = vpaddlq_s16(vmull_s8(vget_low_s8(xs), vget_low_s8(ws)));
    const int32x4_t hi = vpaddlq_s16(vmull_s8(vget_high_s8(xs), vget_high_s8(ws)));
    const int32x2_t a = vpadd_s32(vget_low_s32(lo), vget_high_s32(lo));
    const int32x2_t b = vpadd_s32(vget_low_s32(hi), vget_high_s32(hi));
    return vaddq_s32(acc, vcombine_s32(a, b));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const int16x4_t h = vqmovn_s32(v);
    const int8x8_t b = vqmovn_s16(vcombine_s16(h, h));
    const std::int32_t word = vget_lane_s32(vreinterpret_s32_s8(b), 0);
    std::memcpy(dst, &word, 4);
  }
};

template struct Kernels<xsimd::neon>;
template struct KernelsI8<OpsNeon>;

const KernelSet& kernel_set_NEON() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::neon>, KernelsI8<OpsNeon>, SearchKernelsSimd<xsimd::neon>>(KernelPath::NEON);
  return set;
}

}  // namespace lmm::detail
