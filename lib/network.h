// What every call that runs a network shares: the argument checks, the workspace's buffers, and
// run_rows, the one loop that stages inputs, runs a network through the model's kernels
// max_batch rows at a time and hands its outputs on. Nothing here allocates.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "format/model_access.h"
#include "kernels/int8_rules.h"
#include "kernels/packed.h"
#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/workspace.h"

namespace lmm::detail {

// The library's view of a workspace's buffers.
struct WorkspaceAccess {
  explicit WorkspaceAccess(Workspace& w) noexcept : ws(w) {}
  std::size_t max_batch() const noexcept { return ws.max_batch_; }
  std::size_t input_stride() const noexcept { return ws.input_stride_; }
  std::size_t width() const noexcept { return ws.width_; }
  float* input() const noexcept { return ws.input_; }
  float* ping() const noexcept { return ws.ping_; }
  float* pong() const noexcept { return ws.pong_; }
  std::uint32_t* indices() const noexcept { return ws.indices_; }
  std::uint8_t* quantised() const noexcept { return ws.quantised_; }
  Workspace& ws;
};

// InvalidArgument naming `what` and the first value that is NaN or infinite.
Status check_finite(Span<const float> v, const char* what);
// A call's result `v` (rows of `row_size` values): NonFinite naming `what`, the row and the value
// where one is NaN or infinite (finite inputs far outside the training data can overflow); checked
// with the model's kernel path.
Status check_result(const Model::Impl& m, Span<const float> v, std::size_t row_size, const char* what);
// InvalidArgument unless `v` has `expected` values.
Status check_size(Span<const float> v, std::size_t expected, const char* what);
// `v` holds `rows` rows of `size` values: check_size against rows * size, an error where that
// product does not fit a size_t (a huge row count would otherwise wrap around and pass).
Status check_rows(Span<const float> v, std::size_t rows, std::size_t size, const char* what);
// WorkspaceTooSmall unless `workspace` has room for `net`.
Status check_workspace(Workspace& workspace, const PackedNetwork& net);
// The packed network of `role` (float32, int8 or both kinds of layer), or MissingData naming it.
Result<const PackedNetwork*> runnable_network(const Model& model, NetworkRole role);

// Runs `net` on `rows` staged inputs (ws.input(), row stride ws.input_stride()); returns the
// buffer holding the outputs before the output normalisation (row stride ws.width()). The
// staged inputs are left as they were.
const float* run_network(const Model::Impl& m, const PackedNetwork& net, std::size_t rows,
                         const WorkspaceAccess& ws) noexcept;

// Output `o` of a network output row `src` in the network's own units: src[o] * std + mean, a
// product and then a sum, as the format defines.
inline float denormalised(const PackedNetwork& net, const float* src, std::uint32_t o) noexcept {
  if (net.output_mean.empty()) return src[o];
  return denormalise(src[o], net.output_std[o], net.output_mean[o]);
}

// Outputs [first, first + count) of `rows` result rows (stride `stride`), denormalised, into
// dst (row stride `count`).
void write_outputs(const PackedNetwork& net, const float* result, std::size_t stride, std::size_t rows,
                   std::uint32_t first, std::uint32_t count, float* dst) noexcept;

// The loop every call runs its network with (after its checks, and check_workspace): for each
// chunk of at most ws.max_batch() rows, stage(row, input) fills the network input of row `row`
// (of `rows`), the network runs, and emit(first_row, n, result) takes the n result rows (row
// stride ws.width(), before the output normalisation; the staged inputs are still in
// ws.input()). Everything a chunk reads is staged before anything of it is emitted, so outputs
// may overwrite the inputs of the rows being emitted.
template <class Stage, class Emit>
void run_rows(const Model::Impl& m, const PackedNetwork& net, std::size_t rows, const WorkspaceAccess& ws,
              Stage&& stage, Emit&& emit) noexcept {
  for (std::size_t done = 0; done < rows;) {
    const std::size_t n = std::min(ws.max_batch(), rows - done);
    for (std::size_t r = 0; r < n; ++r) stage(done + r, ws.input() + r * ws.input_stride());
    emit(done, n, run_network(m, net, n, ws));
    done += n;
  }
}

}  // namespace lmm::detail
