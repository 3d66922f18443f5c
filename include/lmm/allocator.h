// Where lmm's large buffers come from: a model's copy of its file and its repacked weights,
// workspaces, tick scratch and search indices. By default the C runtime's aligned allocation; an
// engine routes them to its own allocator (a memory budget, a tagged heap) with set_allocator.
// Small bookkeeping (names, layouts, error messages) stays with the global operator new.
#pragma once

#include <cstddef>

#include "lmm/export.h"
#include "lmm/status.h"

namespace lmm {

struct Allocator {
  // Returns `bytes` (> 0, a multiple of `alignment`) aligned to `alignment` (a power of two, 64
  // today), or nullptr when there is no memory: the call that needed it then fails as it does when
  // the system is out of memory (a load with IoError, a Workspace empty: max_batch() == 0). In a
  // build without exceptions (LMM_NO_EXCEPTIONS), running out while loading ends the program.
  void* (*allocate)(void* user, std::size_t bytes, std::size_t alignment) = nullptr;
  // Gives back memory `allocate` returned, with the size it was asked for.
  void (*deallocate)(void* user, void* memory, std::size_t bytes) = nullptr;
  // Passed to both, as it was when the memory was allocated.
  void* user = nullptr;
};

// Installs `allocator` for every allocation from now on; both functions null restores the
// default. Memory always goes back to the allocator it came from, whatever is installed later, so
// an allocator must outlive what was allocated from it (the models, workspaces and indices made
// while it was installed). Safe to call from any thread; meant for start-up. InvalidArgument, and
// nothing changed, when exactly one of the two functions is null.
LMM_API Status set_allocator(const Allocator& allocator);

// The allocator installed now (both functions null: the default).
LMM_API Allocator current_allocator() noexcept;

}  // namespace lmm
