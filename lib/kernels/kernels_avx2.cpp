// AVX2 + FMA kernels: float, and int8 with maddubs on |q| and sign-adjusted weights (psignb),
// so no int16 pair can saturate; compiled with this instruction set's flags only.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

namespace lmm::detail {

using Avx2 = xsimd::fma3<xsimd::avx2>;

template <>
struct FloatTuning<Avx2> : FloatTuningDefaults {
  static constexpr int kBatchRows = 6;
  static constexpr int kBatchRegs = 2;
};

struct OpsAvx2 : OpsDefaults<Avx2> {
  static constexpr int kBlockPanels = 1;  // a batch tile's columns, contiguous
  static V dot(V acc, V x, V w) noexcept {
    const V pairs = _mm256_maddubs_epi16(_mm256_sign_epi8(x, x), _mm256_sign_epi8(w, x));
    return _mm256_add_epi32(acc, _mm256_madd_epi16(pairs, _mm256_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const __m128i w16 = _mm_packs_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(dst), _mm_packs_epi16(w16, w16));
  }
  // Inputs in [0, 127] (after a ReLU) need no sign adjustment: a pair of products is at most
  // 2 * 127 * 127 = 32258, inside int16, so maddubs cannot saturate. Two instructions fewer per
  // dot product.
  struct NonNegative;
};

struct OpsAvx2::NonNegative : OpsAvx2 {
  static V dot(V acc, V x, V w) noexcept {
    return _mm256_add_epi32(acc, _mm256_madd_epi16(_mm256_maddubs_epi16(x, w), _mm256_set1_epi16(1)));
  }
};

template struct Kernels<Avx2>;
template struct KernelsI8<OpsAvx2>;

const KernelSet& kernel_set_AVX2() noexcept {
  static const KernelSet set = make_set<Kernels<Avx2>, KernelsI8<OpsAvx2>, SearchKernelsSimd<Avx2>>(KernelPath::AVX2);
  return set;
}

}  // namespace lmm::detail
