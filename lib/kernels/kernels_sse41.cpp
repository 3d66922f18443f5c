// SSE4.1 kernels: float, and int8 with pmaddubsw on |q| and sign-adjusted weights (SSSE3).
#ifndef LMM_SINGLE_ACCUMULATORS
#define LMM_SINGLE_ACCUMULATORS 8
#endif
#ifndef LMM_BATCH_ROWS
#define LMM_BATCH_ROWS 3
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

#include <smmintrin.h>

namespace lmm::detail {

struct OpsSse41 {
  using Arch = xsimd::sse4_1;
  using V = __m128i;
  static constexpr std::uint32_t L = 4;
  static constexpr bool kOffset = false;
  static V zero() noexcept { return _mm_setzero_si128(); }
  static V load(const std::int8_t* p) noexcept { return _mm_load_si128(reinterpret_cast<const __m128i*>(p)); }
  static V broadcast4(const std::uint8_t* q) noexcept {
    std::int32_t v;
    std::memcpy(&v, q, 4);
    return _mm_set1_epi32(v);
  }
  static V dot(V acc, V x, V w) noexcept {
    const V pairs = _mm_maddubs_epi16(_mm_sign_epi8(x, x), _mm_sign_epi8(w, x));
    return _mm_add_epi32(acc, _mm_madd_epi16(pairs, _mm_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const __m128i w16 = _mm_packs_epi32(v, v);
    const int bytes = _mm_cvtsi128_si32(_mm_packs_epi16(w16, w16));
    std::memcpy(dst, &bytes, 4);
  }
};

template struct Kernels<xsimd::sse4_1>;
template struct KernelsI8<OpsSse41>;
}  // namespace lmm::detail
