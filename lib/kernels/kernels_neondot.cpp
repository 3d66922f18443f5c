// aarch64 int8 kernels with the dot-product extension (sdot: signed x signed, 4 per lane).
// Compiled with -march=armv8.2-a+dotprod; chosen only when the CPU reports asimddp.
#define LMM_I8_BATCH_REGS 4
#include "kernels/kernels_i8_impl.hpp"

#include <arm_neon.h>

namespace lmm::detail {

struct OpsNeonDot {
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
  static V dot(V acc, V x, V w) noexcept { return vdotq_s32(acc, vreinterpretq_s8_s32(x), vreinterpretq_s8_s32(w)); }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const int16x4_t h = vqmovn_s32(v);
    const int8x8_t b = vqmovn_s16(vcombine_s16(h, h));
    const std::int32_t word = vget_lane_s32(vreinterpret_s32_s8(b), 0);
    std::memcpy(dst, &word, 4);
  }
};

template struct KernelsI8<OpsNeonDot>;
}  // namespace lmm::detail
