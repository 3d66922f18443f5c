// Caller-owned scratch memory for the calls that run a network (decompress, step, project and
// their batch forms). Build one per thread (a Model is shared, a Workspace is not), once, outside
// the hot path: the calls themselves never allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include "lmm/export.h"

#include "lmm/model.h"

namespace lmm {

namespace detail {
struct WorkspaceAccess;
}

class LMM_API Workspace {
 public:
  Workspace() noexcept = default;
  // Room for every network of `model` (the widest layer and input of any of them), for batches
  // of up to `max_batch` rows. Batch calls with more rows than that are processed max_batch rows
  // at a time. If the allocation fails, the
  // workspace is empty (max_batch() == 0) and calls using it return WorkspaceTooSmall.
  explicit Workspace(const Model& model, std::size_t max_batch = 1) noexcept;
  Workspace(Workspace&&) noexcept = default;
  Workspace& operator=(Workspace&&) noexcept = default;

  std::size_t max_batch() const noexcept { return max_batch_; }
  std::size_t bytes() const noexcept { return bytes_; }

 private:
  friend struct detail::WorkspaceAccess;
  struct Free {
    void operator()(void* p) const noexcept;
  };
  std::unique_ptr<void, Free> memory_;
  std::size_t max_batch_ = 0, bytes_ = 0, input_stride_ = 0, width_ = 0;
  float* input_ = nullptr;
  float* ping_ = nullptr;
  float* pong_ = nullptr;
  std::uint32_t* indices_ = nullptr;
  std::uint8_t* quantised_ = nullptr;
};

}  // namespace lmm
