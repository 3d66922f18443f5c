// Aligned allocation through the installed lmm::Allocator. Each block starts with a header, one
// alignment unit long, that records the allocator it came from, so that it goes back there even
// after set_allocator installed another.
#include "util/aligned.h"

#include <cstdlib>
#include <cstring>
#include <limits>
#include <mutex>

#include "lmm/allocator.h"

#if defined(_WIN32)
#include <malloc.h>  // _aligned_malloc, _aligned_free
#endif

namespace lmm {
namespace detail {
namespace {

// The Windows C runtimes (MSVC's and MinGW's) have no std::aligned_alloc, and memory from
// _aligned_malloc must go back through _aligned_free, not free.
void* system_allocate(void*, std::size_t bytes, std::size_t alignment) {
#if defined(_WIN32)
  return _aligned_malloc(bytes, alignment);
#else
  return std::aligned_alloc(alignment, bytes);  // C++17: the size must be a multiple of the alignment
#endif
}

void system_deallocate(void*, void* memory, std::size_t) {
#if defined(_WIN32)
  _aligned_free(memory);
#else
  std::free(memory);
#endif
}

struct Header {
  void (*deallocate)(void* user, void* memory, std::size_t bytes);
  void* user;
  std::size_t bytes;  // the whole block, header included
};
static_assert(sizeof(Header) <= kAlignment, "the header must fit in front of the aligned data");

std::mutex allocator_mutex;
Allocator installed;  // both null: the system's

Allocator effective() noexcept {
  std::lock_guard<std::mutex> lock(allocator_mutex);
  if (installed.allocate == nullptr) return Allocator{system_allocate, system_deallocate, nullptr};
  return installed;
}

}  // namespace

void* aligned_allocate(std::size_t bytes) noexcept {
  if (bytes > std::numeric_limits<std::size_t>::max() - 2 * kAlignment) return nullptr;
  const std::size_t rounded = bytes == 0 ? kAlignment : (bytes + kAlignment - 1) / kAlignment * kAlignment;
  const std::size_t total = rounded + kAlignment;
  const Allocator a = effective();
  auto* block = static_cast<unsigned char*>(a.allocate(a.user, total, kAlignment));
  if (block == nullptr) return nullptr;
  const Header h{a.deallocate, a.user, total};
  std::memcpy(block, &h, sizeof h);
  return block + kAlignment;
}

void aligned_free(void* p) noexcept {
  if (p == nullptr) return;
  unsigned char* block = static_cast<unsigned char*>(p) - kAlignment;
  Header h{};
  std::memcpy(&h, block, sizeof h);
  h.deallocate(h.user, block, h.bytes);
}

}  // namespace detail

Status set_allocator(const Allocator& allocator) {
  if ((allocator.allocate == nullptr) != (allocator.deallocate == nullptr))
    return Status(ErrorCode::InvalidArgument, "set_allocator: give both allocate and deallocate, or neither");
  std::lock_guard<std::mutex> lock(detail::allocator_mutex);
  detail::installed = allocator;
  return Status::success();
}

Allocator current_allocator() noexcept {
  std::lock_guard<std::mutex> lock(detail::allocator_mutex);
  return detail::installed;
}

}  // namespace lmm
