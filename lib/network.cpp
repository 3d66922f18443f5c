// The workspace, the argument checks and the chain of dense layers through the model's kernel
// path: what decompress.cpp and matching.cpp run their networks with (network.h).
#include "network.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "util/aligned.h"

namespace lmm {

void Workspace::Free::operator()(void* p) const noexcept { detail::aligned_free(p); }

// Sized for the widest layer and the widest input of every network of the model.
Workspace::Workspace(const Model& model, std::size_t max_batch) noexcept {
  const Model::Impl& m = detail::ModelAccess::impl(model);
  std::size_t width = detail::kPanel, inputs = detail::kPanel;
  for (const auto& p : m.packed) {
    if (!p) continue;
    width = std::max<std::size_t>(width, p->max_width_padded);
    inputs = std::max<std::size_t>(inputs, detail::pad_to_panel(p->inputs));
  }
  if (max_batch == 0) return;
  // Per row: the input, two activation buffers (floats) and the quantised activations (bytes);
  // once: the indices and alignment slack. A max_batch whose buffers cannot be addressed (with
  // room left to round up to the alignment) leaves the workspace empty.
  const std::size_t per_row = (inputs + 2 * width) * sizeof(float) + width;
  const std::size_t fixed = width * sizeof(std::uint32_t) + 4 * detail::kAlignment;
  if (max_batch > (std::numeric_limits<std::size_t>::max() - fixed - detail::kAlignment) / per_row) return;
  const std::size_t bytes = max_batch * per_row + fixed;
  void* memory = detail::aligned_allocate(bytes);
  if (!memory) return;
  std::memset(memory, 0, bytes);
  memory_.reset(memory);
  auto* f = static_cast<float*>(memory);
  input_ = f;
  ping_ = input_ + max_batch * inputs;
  pong_ = ping_ + max_batch * width;
  indices_ = reinterpret_cast<std::uint32_t*>(pong_ + max_batch * width);
  quantised_ = reinterpret_cast<std::uint8_t*>(indices_ + width);
  max_batch_ = max_batch;
  bytes_ = bytes;
  input_stride_ = inputs;
  width_ = width;
}

namespace detail {

Status check_finite(Span<const float> v, const char* what) {
  if (all_finite_portable(v.data(), v.size())) return Status::success();
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return Status(ErrorCode::InvalidArgument,
                    std::string(what) + "[" + std::to_string(i) + "] is not a finite number");
  return Status::success();
}

Status check_result(const Model::Impl& m, Span<const float> v, std::size_t row_size, const char* what) {
  if (m.kernels->all_finite(v.data(), v.size())) return Status::success();
  std::size_t i = 0;
  while (i < v.size() && std::isfinite(v[i])) ++i;
  return Status(ErrorCode::NonFinite, std::string(what) + " row " + std::to_string(i / row_size) + " value " +
                                          std::to_string(i % row_size) + " is " + std::to_string(v[i]) +
                                          ": the input is far outside what the model was trained on");
}

Status check_size(Span<const float> v, std::size_t expected, const char* what) {
  if (v.size() == expected) return Status::success();
  return Status(ErrorCode::InvalidArgument, std::string(what) + " has " + std::to_string(v.size()) +
                                                " values, expected " + std::to_string(expected));
}

Status check_rows(Span<const float> v, std::size_t rows, std::size_t size, const char* what) {
  if (size != 0 && rows > std::numeric_limits<std::size_t>::max() / size)
    return Status(ErrorCode::InvalidArgument, std::string(what) + ": " + std::to_string(rows) + " rows of " +
                                                  std::to_string(size) + " values do not fit in memory");
  return check_size(v, rows * size, what);
}

Status check_workspace(Workspace& workspace, const PackedNetwork& net) {
  const WorkspaceAccess ws(workspace);
  if (ws.max_batch() == 0 || ws.width() < net.max_width_padded || ws.input_stride() < pad_to_panel(net.inputs))
    return Status(ErrorCode::WorkspaceTooSmall, "the workspace is empty or was built for a smaller model");
  return Status::success();
}

Result<const PackedNetwork*> runnable_network(const Model& model, NetworkRole role) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "the network call"); !loaded) return loaded;
  const Model::Impl& m = ModelAccess::impl(model);
  if (!m.network_by_role[static_cast<int>(role)])
    return Status(ErrorCode::MissingData, m.name + ": has no " + network_role_name(role));
  return m.packed_network(role);
}

const float* run_network(const Model::Impl& m, const PackedNetwork& net, std::size_t rows,
                         const WorkspaceAccess& ws) noexcept {
  const float* in = ws.input();
  std::size_t in_stride = ws.input_stride();
  float* out = ws.ping();
  if (net.int8()) {
    // The format's int8 arithmetic starts from the normalised input, in float32: (v - mean) / std.
    for (std::size_t r = 0; r < rows; ++r) {
      const float* src = ws.input() + r * ws.input_stride();
      float* dst = ws.ping() + r * ws.width();
      for (std::uint32_t i = 0; i < net.inputs; ++i) dst[i] = (src[i] - net.input_mean[i]) / net.input_std[i];
    }
    in = ws.ping();
    in_stride = ws.width();
    out = ws.pong();
  }
  for (const PackedStep& step : net.steps) {
    if (step.is_float) {
      const PackedDense& layer = net.layers[step.index];
      if (rows == 1) {
        m.kernels->dense_single(layer, in, out, ws.indices());
      } else {
        m.kernels->dense_batch(layer, in, in_stride, out, ws.width(), rows);
      }
    } else {
      const PackedDenseI8& layer = net.layers_i8[step.index];
      if (rows == 1) {
        m.kernels->dense_i8_single(layer, in, out, ws.quantised());
      } else {
        m.kernels->dense_i8_batch(layer, in, in_stride, out, ws.width(), rows, ws.quantised());
      }
    }
    in = out;
    in_stride = ws.width();
    out = (out == ws.ping()) ? ws.pong() : ws.ping();
  }
  return in;
}

void write_outputs(const PackedNetwork& net, const float* result, std::size_t stride, std::size_t rows,
                   std::uint32_t first, std::uint32_t count, float* dst) noexcept {
  for (std::size_t r = 0; r < rows; ++r) {
    const float* src = result + r * stride;
    float* row = dst + r * count;
    if (net.output_mean.empty()) {
      std::memcpy(row, src + first, count * sizeof(float));
    } else {
      for (std::uint32_t o = 0; o < count; ++o) row[o] = denormalised(net, src, first + o);
    }
  }
}

}  // namespace detail
}  // namespace lmm
