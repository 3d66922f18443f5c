// SSE4.1 kernels: float, and int8 with pmaddubsw on |q| and sign-adjusted weights (SSSE3).
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <smmintrin.h>

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::sse4_1> : FloatTuningDefaults {};

struct OpsSse41 : OpsDefaults<xsimd::sse4_1> {
  static constexpr int kBatchRegs = 4;
  static V dot(V acc, V x, V w) noexcept {
    const V pairs = _mm_maddubs_epi16(_mm_sign_epi8(x, x), _mm_sign_epi8(w, x));
    return _mm_add_epi32(acc, _mm_madd_epi16(pairs, _mm_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const __m128i w16 = _mm_packs_epi32(v, v);
    const int bytes = _mm_cvtsi128_si32(_mm_packs_epi16(w16, w16));
    std::memcpy(dst, &bytes, 4);
  }
  struct NonNegative;  // as OpsAvx2::NonNegative (kernels_avx2.cpp)
};

struct OpsSse41::NonNegative : OpsSse41 {
  static V dot(V acc, V x, V w) noexcept {
    return _mm_add_epi32(acc, _mm_madd_epi16(_mm_maddubs_epi16(x, w), _mm_set1_epi16(1)));
  }
};

template struct Kernels<xsimd::sse4_1>;
template struct KernelsI8<OpsSse41>;

const KernelSet& kernel_set_SSE41() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::sse4_1>, KernelsI8<OpsSse41>, SearchKernelsSimd<xsimd::sse4_1>>(KernelPath::SSE41);
  return set;
}

}  // namespace lmm::detail
