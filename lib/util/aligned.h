// 64-byte aligned storage: file bytes are read into it so that 64-aligned vectors in the file
// are 64-aligned in memory, and packed weights use it so the kernels can use aligned loads.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "util/exceptions.h"

namespace lmm::detail {

constexpr std::size_t kAlignment = 64;

// The library's only aligned allocation and release: every aligned buffer comes from here, through
// the allocator lmm::set_allocator installed (lib/util/aligned.cpp). Returns `bytes` rounded up to
// a whole number of kAlignment blocks (at least one), or nullptr when that is not addressable or
// memory is short.
void* aligned_allocate(std::size_t bytes) noexcept;

// Releases memory from aligned_allocate (nullptr is a no-op), to the allocator it came from.
void aligned_free(void* p) noexcept;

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
