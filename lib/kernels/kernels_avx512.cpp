// AVX-512 kernels: float, and int8 with AVX-512BW (maddubs on |q| and sign-adjusted weights, so
// no int16 pair can saturate); compiled with this instruction set's flags only.
// 16 registers of outputs per block (256 floats): the 338-wide output layer takes two passes over
// the hidden layer's non-zero inputs instead of three, over 1 KB contiguous rows. On the demo
// model, six paired runs gave 5.5-7.4 us per pose against 5.7-7.6 us with 8 (won 4 of 6: within
// this machine's noise); 12 and 24 were slower.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::avx512bw> : FloatTuningDefaults {
  static constexpr int kSingleAccumulators = 16;
  static constexpr int kBatchRows = 12;
  static constexpr int kBatchRegs = 2;
};

struct OpsAvx512Bw : OpsDefaults<xsimd::avx512bw> {
  static constexpr int kBatchRows = 4;  // 16 accumulators, 4 weight registers, |x|, its signs, temporaries
  static constexpr int kBatchRegs = 4;
  static constexpr int kBlockPanels = 4;  // a batch tile's columns, contiguous
  static constexpr int kAccumulators = 16;
  static V dot(V acc, V x, V w) noexcept {
    const __mmask64 negative = _mm512_movepi8_mask(x);
    const V signed_w = _mm512_mask_sub_epi8(w, negative, _mm512_setzero_si512(), w);
    const V pairs = _mm512_maddubs_epi16(_mm512_abs_epi8(x), signed_w);
    return _mm512_add_epi32(acc, _mm512_madd_epi16(pairs, _mm512_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), _mm512_cvtepi32_epi8(v));
  }
  struct NonNegative;  // as OpsAvx2::NonNegative (kernels_avx2.cpp)
};

struct OpsAvx512Bw::NonNegative : OpsAvx512Bw {
  static V dot(V acc, V x, V w) noexcept {
    return _mm512_add_epi32(acc, _mm512_madd_epi16(_mm512_maddubs_epi16(x, w), _mm512_set1_epi16(1)));
  }
};

template struct Kernels<xsimd::avx512bw>;
template struct KernelsI8<OpsAvx512Bw>;

const KernelSet& kernel_set_AVX512() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::avx512bw>, KernelsI8<OpsAvx512Bw>, SearchKernelsSimd<xsimd::avx512bw>>(
          KernelPath::AVX512);
  return set;
}

}  // namespace lmm::detail
