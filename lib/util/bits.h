// Bit scans, population counts and cache prefetches that GCC, Clang (also MinGW's) and MSVC all
// compile: the library's only use of compiler builtins for them. The functions are `static`: the
// per-instruction-set kernel files include them, and those must never share an inline function
// (the linker could hand the AVX-512 file's copy to the SSE2 path; see kernels/kernels_impl.hpp).
#pragma once

#include <cstdint>

#if defined(_MSC_VER) && !defined(__clang__)
#include <intrin.h>  // _BitScanForward, __popcnt
#if defined(_M_X64) || defined(_M_IX86)
#include <xmmintrin.h>  // _mm_prefetch
#endif
#endif

namespace lmm::detail {

// The index of the lowest set bit of x; x must not be 0 (as for __builtin_ctz).
static inline std::uint32_t count_trailing_zeros(std::uint32_t x) noexcept {
#if defined(_MSC_VER) && !defined(__clang__)
  unsigned long index = 0;
  _BitScanForward(&index, x);
  return static_cast<std::uint32_t>(index);
#else
  return static_cast<std::uint32_t>(__builtin_ctz(x));
#endif
}

// The number of set bits of x.
static inline std::uint32_t popcount(std::uint32_t x) noexcept {
#if defined(_MSC_VER) && !defined(__clang__)
#if defined(_M_X64) || defined(_M_IX86)
  // __popcnt is the POPCNT instruction, which every CPU with the SIMD paths that call this has.
  return static_cast<std::uint32_t>(__popcnt(x));
#else
  x = x - ((x >> 1) & 0x55555555u);
  x = (x & 0x33333333u) + ((x >> 2) & 0x33333333u);
  return (((x + (x >> 4)) & 0x0F0F0F0Fu) * 0x01010101u) >> 24;
#endif
#else
  return static_cast<std::uint32_t>(__builtin_popcount(x));
#endif
}

// A hint to bring the cache line holding p in for reading; no effect on the results.
static inline void prefetch_read(const void* p) noexcept {
#if defined(_MSC_VER) && !defined(__clang__)
#if defined(_M_X64) || defined(_M_IX86)
  _mm_prefetch(static_cast<const char*>(p), _MM_HINT_T0);
#else
  (void)p;
#endif
#else
  __builtin_prefetch(p);
#endif
}

}  // namespace lmm::detail
