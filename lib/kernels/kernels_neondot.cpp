// aarch64 int8 kernels with the dot-product extension (sdot: signed x signed, 4 per lane), with
// the NEON path's float kernels (kernels_neon64.cpp). Compiled with -march=armv8.2-a+dotprod;
// chosen only when the CPU reports asimddp.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <arm_neon.h>

namespace lmm::detail {

struct OpsNeonDot : OpsDefaults<xsimd::neon64> {
  static constexpr int kBatchRegs = 4;
  static V dot(V acc, V x, V w) noexcept { return vdotq_s32(acc, vreinterpretq_s8_s32(x), vreinterpretq_s8_s32(w)); }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const int16x4_t h = vqmovn_s32(v);
    const int8x8_t b = vqmovn_s16(vcombine_s16(h, h));
    const std::int32_t word = vget_lane_s32(vreinterpret_s32_s8(b), 0);
    std::memcpy(dst, &word, 4);
  }
};

template struct KernelsI8<OpsNeonDot>;

const KernelSet& kernel_set_NEONDOT() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::neon64>, KernelsI8<OpsNeonDot>, SearchKernelsSimd<xsimd::neon64>>(KernelPath::NEONDOT);
  return set;
}

}  // namespace lmm::detail
