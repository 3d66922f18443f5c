// AVX-512 VNNI int8 kernels (vpdpbusd: unsigned inputs, stored as q + 128, times signed
// weights; the 128 * sum(w) this adds is subtracted in the epilogue).
#include "kernels/kernels_i8_impl.hpp"

#include <immintrin.h>

namespace lmm::detail {

struct OpsAvx512Vnni {
  using Arch = xsimd::avx512bw;
  using V = __m512i;
  static constexpr std::uint32_t L = 16;
  static constexpr bool kOffset = true;
  static V zero() noexcept { return _mm512_setzero_si512(); }
  static V load(const std::int8_t* p) noexcept { return _mm512_load_si512(p); }
  static V broadcast4(const std::uint8_t* q) noexcept {
    std::int32_t v;
    std::memcpy(&v, q, 4);
    return _mm512_set1_epi32(v);
  }
  static V dot(V acc, V x, V w) noexcept { return _mm512_dpbusd_epi32(acc, x, w); }
  static void store_q(V v, std::uint8_t* dst, bool offset) noexcept {
    __m128i bytes = _mm512_cvtepi32_epi8(v);
    if (offset) bytes = _mm_xor_si128(bytes, _mm_set1_epi8(static_cast<char>(0x80)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), bytes);
  }
};

template struct KernelsI8<OpsAvx512Vnni>;
}  // namespace lmm::detail
