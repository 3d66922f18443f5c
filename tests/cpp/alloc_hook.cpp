// Replaces the global operator new/delete of the test binary with counting versions, so tests
// can assert that a call does not allocate. Kept in its own file: GCC's mismatched-new-delete
// analysis misfires when the replacement is visible next to its callers.
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
thread_local std::size_t g_allocations = 0;
}

std::size_t lmm_test_allocations() noexcept { return g_allocations; }

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
