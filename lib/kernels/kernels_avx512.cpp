// AVX-512 kernels: float, and int8 with AVX-512BW (maddubs on |q| and sign-adjusted weights, so
// no int16 pair can saturate); compiled with this instruction set's flags only.
// 16 registers of outputs per block (256 floats): the 338-wide output layer takes two passes over
// the hidden layer's non-zero inputs instead of three, over 1 KB contiguous rows. On the demo
// model, six paired runs gave 5.5-7.4 us per pose against 5.7-7.6 us with 8 (won 4 of 6: within
// this machine's noise); 12 and 24 were slower.
#ifndef LMM_SINGLE_ACCUMULATORS
#define LMM_SINGLE_ACCUMULATORS 16
#endif
#ifndef LMM_BATCH_ROWS
#define LMM_BATCH_ROWS 12
#endif
#ifndef LMM_BATCH_REGS
#define LMM_BATCH_REGS 2
#endif
#ifndef LMM_PREFETCH_ROWS
#define LMM_PREFETCH_ROWS 4
#endif
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"

namespace lmm::detail {

struct OpsAvx512Bw {
  using Arch = xsimd::avx512bw;
  using V = __m512i;
  static constexpr std::uint32_t L = 16;
  static constexpr bool kOffset = false;
  static V zero() noexcept { return _mm512_setzero_si512(); }
  static V load(const std::int8_t* p) noexcept { return _mm512_load_si512(p); }
  static V broadcast4(const std::uint8_t* q) noexcept {
    std::int32_t v;
    std::memcpy(&v, q, 4);
    return _mm512_set1_epi32(v);
  }
  static V dot(V acc, V x, V w) noexcept {
    const __mmask64 negative = _mm512_movepi8_mask(x);
    const V signed_w = _mm512_mask_sub_epi8(w, negative, _mm512_setzero_si512(), w);
    const V pairs = _mm512_maddubs_epi16(_mm512_abs_epi8(x), signed_w);
    return _mm512_add_epi32(acc, _mm512_madd_epi16(pairs, _mm512_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), _mm512_cvtepi32_epi8(v));
  }
};

template struct Kernels<xsimd::avx512bw>;
template struct KernelsI8<OpsAvx512Bw>;
}  // namespace lmm::detail
