// 64-byte aligned storage: file bytes are read into it so that 64-aligned vectors in the file
// are 64-aligned in memory, and packed weights use it so the kernels can use aligned loads.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "util/exceptions.h"

#if defined(_WIN32)
#include <malloc.h>  // _aligned_malloc, _aligned_free
#endif

namespace lmm::detail {

constexpr std::size_t kAlignment = 64;

// The library's only aligned allocation and release: every aligned buffer comes from here (an
// allocator hook belongs in these two functions). Returns `bytes` rounded up to a whole number of
// kAlignment blocks (at least one), or nullptr when that is not addressable or memory is short.
// The Windows C runtimes (MSVC's and MinGW's) have no std::aligned_alloc, and memory from
// _aligned_malloc must go back through _aligned_free, not free.
inline void* aligned_allocate(std::size_t bytes) noexcept {
  if (bytes > std::numeric_limits<std::size_t>::max() - kAlignment) return nullptr;
  const std::size_t rounded = bytes == 0 ? kAlignment : (bytes + kAlignment - 1) / kAlignment * kAlignment;
#if defined(_WIN32)
  return _aligned_malloc(rounded, kAlignment);
#else
  return std::aligned_alloc(kAlignment, rounded);  // C++17: the size must be a multiple of the alignment
#endif
}

// Releases memory from aligned_allocate (nullptr is a no-op).
inline void aligned_free(void* p) noexcept {
#if defined(_WIN32)
  _aligned_free(p);
#else
  std::free(p);
#endif
}

template <class T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) LMM_THROW_BAD_ALLOC();
    void* p = aligned_allocate(n * sizeof(T));
    if (!p) LMM_THROW_BAD_ALLOC();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { aligned_free(p); }

  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
  template <class U>
  bool operator!=(const AlignedAllocator<U>&) const noexcept {
    return false;
  }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

}  // namespace lmm::detail
