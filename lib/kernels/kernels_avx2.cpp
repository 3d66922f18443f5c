// AVX2 + FMA kernels: float, and int8 with maddubs on |q| and sign-adjusted weights (psignb),
// so no int16 pair can saturate; compiled with this instruction set's flags only.
#ifndef LMM_SINGLE_ACCUMULATORS
#define LMM_SINGLE_ACCUMULATORS 8
#endif
#ifndef LMM_BATCH_ROWS
#define LMM_BATCH_ROWS 6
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
namespace {

inline void store_q_256(__m256i v, std::uint8_t* dst, bool offset) noexcept {
  const __m128i w16 = _mm_packs_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  __m128i b8 = _mm_packs_epi16(w16, w16);
  if (offset) b8 = _mm_xor_si128(b8, _mm_set1_epi8(static_cast<char>(0x80)));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(dst), b8);
}

}  // namespace

struct OpsAvx2 {
  using Arch = xsimd::fma3<xsimd::avx2>;
  using V = __m256i;
  static constexpr std::uint32_t L = 8;
  static constexpr bool kOffset = false;
  static V zero() noexcept { return _mm256_setzero_si256(); }
  static V load(const std::int8_t* p) noexcept { return _mm256_load_si256(reinterpret_cast<const __m256i*>(p)); }
  static V broadcast4(const std::uint8_t* q) noexcept {
    std::int32_t v;
    std::memcpy(&v, q, 4);
    return _mm256_set1_epi32(v);
  }
  static V dot(V acc, V x, V w) noexcept {
    const V pairs = _mm256_maddubs_epi16(_mm256_sign_epi8(x, x), _mm256_sign_epi8(w, x));
    return _mm256_add_epi32(acc, _mm256_madd_epi16(pairs, _mm256_set1_epi16(1)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept { store_q_256(v, dst, false); }
};

template struct Kernels<xsimd::fma3<xsimd::avx2>>;
template struct KernelsI8<OpsAvx2>;
}  // namespace lmm::detail
