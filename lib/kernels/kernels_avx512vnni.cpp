// AVX-512 VNNI int8 kernels (vpdpbusd: unsigned inputs, stored as q + 128, times signed
// weights; the 128 * sum(w) this adds is subtracted in the epilogue), with the AVX-512 path's
// float kernels.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <immintrin.h>

namespace lmm::detail {

struct OpsAvx512Vnni : OpsDefaults<xsimd::avx512bw> {
  static constexpr bool kOffset = true;
  static constexpr int kBatchRows = 6;  // 24 accumulators, 4 weight registers and a broadcast of 32
  static constexpr int kBatchRegs = 4;
  static constexpr int kBlockPanels = 4;  // a batch tile's columns, contiguous
  static constexpr int kAccumulators = 16;
  // In place: GCC 12 copies the accumulator around the intrinsic (two register moves per dot
  // product in the tiles); the instruction is the same.
  static V dot(V acc, V x, V w) noexcept {
#if defined(__GNUC__) && !defined(__clang__)
    __asm__("vpdpbusd %2, %1, %0" : "+v"(acc) : "v"(x), "v"(w));
    return acc;
#else
    return _mm512_dpbusd_epi32(acc, x, w);
#endif
  }
  static void store_q(V v, std::uint8_t* dst, bool offset) noexcept {
    __m128i bytes = _mm512_cvtepi32_epi8(v);
    if (offset) bytes = _mm_xor_si128(bytes, _mm_set1_epi8(static_cast<char>(0x80)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), bytes);
  }
};

template struct KernelsI8<OpsAvx512Vnni>;

const KernelSet& kernel_set_AVX512VNNI() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::avx512bw>, KernelsI8<OpsAvx512Vnni>, SearchKernelsSimd<xsimd::avx512bw>>(
          KernelPath::AVX512VNNI);
  return set;
}

}  // namespace lmm::detail
