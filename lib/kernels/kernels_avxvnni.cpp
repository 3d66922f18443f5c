// AVX-VNNI int8 kernels (vpdpbusd on 256-bit registers; inputs stored as q + 128), with the AVX2
// path's float kernels.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <immintrin.h>

namespace lmm::detail {

using Avx2 = xsimd::fma3<xsimd::avx2>;

struct OpsAvxVnni : OpsDefaults<Avx2> {
  static constexpr bool kOffset = true;
  static constexpr int kBatchRows = 6;  // 12 accumulators, 2 weight registers and a broadcast of 16
  static constexpr int kBatchRegs = 2;
  static constexpr int kBlockPanels = 1;    // a batch tile's columns, contiguous
  static constexpr int kAccumulators = 12;  // six blocks at once in the single-pose kernel
  // In place, as on AVX-512 VNNI ({vex}: the AVX-VNNI encoding, not AVX512-VL's).
  static V dot(V acc, V x, V w) noexcept {
#if defined(__GNUC__) && !defined(__clang__)
    __asm__("%{vex%} vpdpbusd %2, %1, %0" : "+x"(acc) : "x"(x), "x"(w));
    return acc;
#else
    return _mm256_dpbusd_avx_epi32(acc, x, w);
#endif
  }
  static void store_q(V v, std::uint8_t* dst, bool offset) noexcept {
    const __m128i w16 = _mm_packs_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    __m128i b8 = _mm_packs_epi16(w16, w16);
    if (offset) b8 = _mm_xor_si128(b8, _mm_set1_epi8(static_cast<char>(0x80)));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(dst), b8);
  }
};

template struct KernelsI8<OpsAvxVnni>;

const KernelSet& kernel_set_AVXVNNI() noexcept {
  static const KernelSet set =
      make_set<Kernels<Avx2>, KernelsI8<OpsAvxVnni>, SearchKernelsSimd<Avx2>>(KernelPath::AVXVNNI);
  return set;
}

}  // namespace lmm::detail
