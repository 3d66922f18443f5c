// AVX-VNNI int8 kernels (vpdpbusd on 256-bit registers; inputs stored as q + 128), with the AVX2
// path's float kernels.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <immintrin.h>

namespace lmm::detail {

using Avx2 = xsimd::fma3<xsimd::avx2>;

struct OpsAvxVnni : OpsDefaults<Avx2> {
  static constexpr bool kOffset = true;
  static V dot(V acc, V x, V w) noexcept { return _mm256_dpbusd_avx_epi32(acc, x, w); }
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
