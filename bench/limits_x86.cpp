// Throughput probes. Each function carries its own target attribute, so this file compiles
// without instruction-set flags and the caller decides (by CPU detection) what may run.
#include "limits.h"

#if defined(__x86_64__)
#include <immintrin.h>

namespace lmm::bench {

#define LMM_ACC12(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11)

__attribute__((target("avx512f"))) float fma_peak_avx512(std::int64_t iterations) {
  __m512 a = _mm512_set1_ps(1.0000001f), b = _mm512_set1_ps(0.9999999f);
#define DECL(i) __m512 c##i = _mm512_set1_ps(float(i));
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm512_fmadd_ps(c##i, a, b);
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile("" : "+v"(a));
  }
  __m512 s = _mm512_add_ps(_mm512_add_ps(_mm512_add_ps(c0, c1), _mm512_add_ps(c2, c3)),
                           _mm512_add_ps(_mm512_add_ps(c4, c5), _mm512_add_ps(c6, c7)));
  s = _mm512_add_ps(s, _mm512_add_ps(_mm512_add_ps(c8, c9), _mm512_add_ps(c10, c11)));
  return _mm512_reduce_add_ps(s);
}

__attribute__((target("avx2,fma"))) float fma_peak_avx2(std::int64_t iterations) {
  __m256 a = _mm256_set1_ps(1.0000001f), b = _mm256_set1_ps(0.9999999f);
#define DECL(i) __m256 c##i = _mm256_set1_ps(float(i));
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm256_fmadd_ps(c##i, a, b);
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile("" : "+x"(a));
  }
  __m256 s = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(c0, c1), _mm256_add_ps(c2, c3)),
                           _mm256_add_ps(_mm256_add_ps(c4, c5), _mm256_add_ps(c6, c7)));
  s = _mm256_add_ps(s, _mm256_add_ps(_mm256_add_ps(c8, c9), _mm256_add_ps(c10, c11)));
  float out[8];
  _mm256_storeu_ps(out, s);
  return out[0] + out[7];
}

// SSE has no FMA: a multiply and an add per multiply-add, as the SSE kernels do.
float fma_peak_sse(std::int64_t iterations) {
  __m128 a = _mm_set1_ps(1.0000001f), b = _mm_set1_ps(0.9999999f);
#define DECL(i) __m128 c##i = _mm_set1_ps(float(i));
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm_add_ps(_mm_mul_ps(c##i, a), b);
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile("" : "+x"(a));
  }
  __m128 s = _mm_add_ps(_mm_add_ps(_mm_add_ps(c0, c1), _mm_add_ps(c2, c3)),
                        _mm_add_ps(_mm_add_ps(c4, c5), _mm_add_ps(c6, c7)));
  s = _mm_add_ps(s, _mm_add_ps(_mm_add_ps(c8, c9), _mm_add_ps(c10, c11)));
  return _mm_cvtss_f32(s);
}

__attribute__((target("avx512f,avx512bw,avx512vnni"))) std::int32_t dot_peak_vnni512(std::int64_t iterations) {
  __m512i a = _mm512_set1_epi8(3), b = _mm512_set1_epi8(-2);
#define DECL(i) __m512i c##i = _mm512_set1_epi32(i);
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm512_dpbusd_epi32(c##i, a, b);
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile("" : "+v"(a));
  }
  __m512i s = _mm512_add_epi32(_mm512_add_epi32(_mm512_add_epi32(c0, c1), _mm512_add_epi32(c2, c3)),
                               _mm512_add_epi32(_mm512_add_epi32(c4, c5), _mm512_add_epi32(c6, c7)));
  s = _mm512_add_epi32(s, _mm512_add_epi32(_mm512_add_epi32(c8, c9), _mm512_add_epi32(c10, c11)));
  return _mm512_reduce_add_epi32(s);
}

__attribute__((target("avx2,avx512f,avx512vl,avx512vnni"))) std::int32_t dot_peak_vnni256(std::int64_t iterations) {
  __m256i a = _mm256_set1_epi8(3), b = _mm256_set1_epi8(-2);
#define DECL(i) __m256i c##i = _mm256_set1_epi32(i);
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm256_dpbusd_epi32(c##i, a, b);
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile("" : "+x"(a));
  }
  __m256i s = _mm256_add_epi32(_mm256_add_epi32(_mm256_add_epi32(c0, c1), _mm256_add_epi32(c2, c3)),
                               _mm256_add_epi32(_mm256_add_epi32(c4, c5), _mm256_add_epi32(c6, c7)));
  s = _mm256_add_epi32(s, _mm256_add_epi32(_mm256_add_epi32(c8, c9), _mm256_add_epi32(c10, c11)));
  return _mm256_extract_epi32(s, 0) + _mm256_extract_epi32(s, 7);
}

// Without VNNI: u8 x s8 pairs (maddubs, int16), pairs of int16 (madd with ones), add. Each
// product has its own (input, weight) pair of registers, the inputs re-dirtied every round, so
// the compiler cannot compute one product and add it several times.
// AVX2 has 16 registers: six accumulators with six inputs, two constants and temporaries spilled
// an accumulator to the stack every round (measured 51 against 96 GMAC/s), so here three inputs
// each meet two different weight constants: still six independent products per round.
__attribute__((target("avx2"))) std::int32_t dot_peak_avx2_maddubs(std::int64_t iterations) {
  const __m256i b0 = _mm256_set1_epi8(-2), b1 = _mm256_set1_epi8(3), ones = _mm256_set1_epi16(1);
  __m256i a0 = _mm256_set1_epi8(3), a1 = _mm256_set1_epi8(4), a2 = _mm256_set1_epi8(5);
  __m256i c0 = _mm256_setzero_si256(), c1 = c0, c2 = c0, c3 = c0, c4 = c0, c5 = c0;
  for (std::int64_t k = 0; k < iterations; ++k) {
    c0 = _mm256_add_epi32(c0, _mm256_madd_epi16(_mm256_maddubs_epi16(a0, b0), ones));
    c1 = _mm256_add_epi32(c1, _mm256_madd_epi16(_mm256_maddubs_epi16(a0, b1), ones));
    c2 = _mm256_add_epi32(c2, _mm256_madd_epi16(_mm256_maddubs_epi16(a1, b0), ones));
    c3 = _mm256_add_epi32(c3, _mm256_madd_epi16(_mm256_maddubs_epi16(a1, b1), ones));
    c4 = _mm256_add_epi32(c4, _mm256_madd_epi16(_mm256_maddubs_epi16(a2, b0), ones));
    c5 = _mm256_add_epi32(c5, _mm256_madd_epi16(_mm256_maddubs_epi16(a2, b1), ones));
    __asm__ volatile("" : "+x"(a0), "+x"(a1), "+x"(a2));
  }
  __m256i s =
      _mm256_add_epi32(_mm256_add_epi32(_mm256_add_epi32(c0, c1), _mm256_add_epi32(c2, c3)), _mm256_add_epi32(c4, c5));
  return _mm256_extract_epi32(s, 0) + _mm256_extract_epi32(s, 7);
}

__attribute__((target("avx512f,avx512bw"))) std::int32_t dot_peak_avx512bw_maddubs(std::int64_t iterations) {
  const __m512i b = _mm512_set1_epi8(-2), ones = _mm512_set1_epi16(1);
#define DECL(i) __m512i c##i = _mm512_set1_epi32(i), a##i = _mm512_set1_epi8(static_cast<char>(3 + (i)));
  LMM_ACC12(DECL)
#undef DECL
  for (std::int64_t k = 0; k < iterations; ++k) {
#define STEP(i) c##i = _mm512_add_epi32(c##i, _mm512_madd_epi16(_mm512_maddubs_epi16(a##i, b), ones));
    LMM_ACC12(STEP)
#undef STEP
    __asm__ volatile(""
                     : "+v"(a0), "+v"(a1), "+v"(a2), "+v"(a3), "+v"(a4), "+v"(a5), "+v"(a6), "+v"(a7), "+v"(a8),
                       "+v"(a9), "+v"(a10), "+v"(a11));
  }
  __m512i s = _mm512_add_epi32(_mm512_add_epi32(_mm512_add_epi32(c0, c1), _mm512_add_epi32(c2, c3)),
                               _mm512_add_epi32(_mm512_add_epi32(c4, c5), _mm512_add_epi32(c6, c7)));
  s = _mm512_add_epi32(s, _mm512_add_epi32(_mm512_add_epi32(c8, c9), _mm512_add_epi32(c10, c11)));
  return _mm512_reduce_add_epi32(s);
}

__attribute__((target("avx512f"))) float read_bandwidth(const float* data, std::size_t floats, std::int64_t passes) {
  __m512 s0 = _mm512_setzero_ps(), s1 = s0, s2 = s0, s3 = s0, s4 = s0, s5 = s0, s6 = s0, s7 = s0;
  for (std::int64_t p = 0; p < passes; ++p) {
    for (std::size_t i = 0; i + kBandwidthChunkFloats <= floats; i += kBandwidthChunkFloats) {
      s0 = _mm512_add_ps(s0, _mm512_load_ps(data + i));
      s1 = _mm512_add_ps(s1, _mm512_load_ps(data + i + 16));
      s2 = _mm512_add_ps(s2, _mm512_load_ps(data + i + 32));
      s3 = _mm512_add_ps(s3, _mm512_load_ps(data + i + 48));
      s4 = _mm512_add_ps(s4, _mm512_load_ps(data + i + 64));
      s5 = _mm512_add_ps(s5, _mm512_load_ps(data + i + 80));
      s6 = _mm512_add_ps(s6, _mm512_load_ps(data + i + 96));
      s7 = _mm512_add_ps(s7, _mm512_load_ps(data + i + 112));
    }
    __asm__ volatile("" : "+v"(s0));
  }
  return _mm512_reduce_add_ps(_mm512_add_ps(_mm512_add_ps(_mm512_add_ps(s0, s1), _mm512_add_ps(s2, s3)),
                                            _mm512_add_ps(_mm512_add_ps(s4, s5), _mm512_add_ps(s6, s7))));
}

__attribute__((target("avx512f"))) float read_streams(const float* data, std::size_t floats, std::size_t streams,
                                                      std::int64_t passes) {
  const std::size_t steps = floats / (streams * kStreamStepFloats);
  const std::size_t per = steps * kStreamStepFloats;  // floats of one stream
  __m512 s0 = _mm512_setzero_ps(), s1 = s0, s2 = s0, s3 = s0;
  for (std::int64_t p = 0; p < passes; ++p) {
    for (std::size_t i = 0; i < per; i += kStreamStepFloats) {
      for (std::size_t s = 0; s < streams; ++s) {
        const float* q = data + s * per + i;
        s0 = _mm512_add_ps(s0, _mm512_load_ps(q));
        s1 = _mm512_add_ps(s1, _mm512_load_ps(q + 16));
        s2 = _mm512_add_ps(s2, _mm512_load_ps(q + 32));
        s3 = _mm512_add_ps(s3, _mm512_load_ps(q + 48));
      }
    }
    __asm__ volatile("" : "+v"(s0));
  }
  return _mm512_reduce_add_ps(_mm512_add_ps(_mm512_add_ps(s0, s1), _mm512_add_ps(s2, s3)));
}

}  // namespace lmm::bench
#endif
