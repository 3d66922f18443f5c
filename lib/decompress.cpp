// The decompression calls: argument checks, staging of the network input, and the chain of
// dense layers through the model's kernel path. Nothing here allocates.
#include "lmm/decompress.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include "format/model_access.h"
#include "kernels/int8_rules.h"
#include "util/half.h"

namespace lmm {

namespace detail {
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
}  // namespace detail

void Workspace::Free::operator()(void* p) const noexcept { std::free(p); }

Workspace::Workspace(const Model& model, std::size_t max_batch) noexcept {
  const Model::Impl& m = detail::ModelAccess::impl(model);
  std::size_t width = detail::kPanel, inputs = detail::kPanel;
  for (const auto& p : m.packed) {
    if (!p) continue;
    width = std::max<std::size_t>(width, p->max_width_padded);
    inputs = std::max<std::size_t>(inputs, detail::pad_to_panel(p->inputs));
  }
  if (max_batch == 0) return;
  const std::size_t floats = max_batch * (inputs + 2 * width);
  const std::size_t bytes =
      floats * sizeof(float) + width * sizeof(std::uint32_t) + max_batch * width + 4 * detail::kAlignment;
  void* memory = std::aligned_alloc(detail::kAlignment,
                                    (bytes + detail::kAlignment - 1) / detail::kAlignment * detail::kAlignment);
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

namespace {

Status bad(ErrorCode code, const std::string& message) { return Status(code, message); }

Status check_finite(Span<const float> v, const char* what) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return bad(ErrorCode::InvalidArgument, std::string(what) + "[" + std::to_string(i) + "] is not a finite number");
  return Status::success();
}

Status check_size(Span<const float> v, std::size_t expected, const char* what) {
  if (v.size() == expected) return Status::success();
  return bad(ErrorCode::InvalidArgument,
             std::string(what) + " has " + std::to_string(v.size()) + " values, expected " + std::to_string(expected));
}

Status check_workspace(Workspace& workspace, const detail::PackedNetwork& net) {
  const detail::WorkspaceAccess ws(workspace);
  if (ws.max_batch() == 0 || ws.width() < net.max_width_padded || ws.input_stride() < detail::pad_to_panel(net.inputs))
    return bad(ErrorCode::WorkspaceTooSmall, "the workspace is empty or was built for a smaller model");
  return Status::success();
}

// The packed network of `role` (float32, int8 or both kinds of layer), or MissingData.
Result<const detail::PackedNetwork*> runnable_network(const Model& model, NetworkRole role) {
  const Model::Impl& m = detail::ModelAccess::impl(model);
  if (!m.network_by_role[static_cast<int>(role)])
    return bad(ErrorCode::MissingData, m.name + ": has no " + network_role_name(role));
  return m.packed_network(role);
}

// Copies database row `frame` of `t` into dst as float.
void read_row(const detail::TensorView& t, std::uint32_t frame, float* dst) noexcept {
  const std::size_t base = std::size_t(frame) * t.cols;
  switch (t.dtype) {
    case DType::F32: std::memcpy(dst, static_cast<const float*>(t.data) + base, t.cols * sizeof(float)); return;
    case DType::F16: {
      const auto* h = static_cast<const std::uint16_t*>(t.data) + base;
      for (std::uint32_t c = 0; c < t.cols; ++c) dst[c] = detail::half_to_float(h[c]);
      return;
    }
    case DType::I8: {
      const auto* q = static_cast<const std::int8_t*>(t.data) + base;
      for (std::uint32_t c = 0; c < t.cols; ++c)
        dst[c] = (t.offsets ? t.offsets[c] : 0.0f) + t.scales[c] * static_cast<float>(q[c]);
      return;
    }
    case DType::I4: {
      const auto* q = static_cast<const std::uint8_t*>(t.data) + std::size_t(frame) * ((t.cols + 1) / 2);
      for (std::uint32_t c = 0; c < t.cols; ++c) {
        dst[c] = (t.offsets ? t.offsets[c] : 0.0f) + t.scales[c] * static_cast<float>(detail::int4_at(q, c));
      }
      return;
    }
  }
}

// Runs `net` on `rows` staged inputs (ws.input(), row stride ws.input_stride()); returns the
// buffer holding the outputs (row stride ws.width()).
const float* run_network(const Model::Impl& m, const detail::PackedNetwork& net, std::size_t rows,
                         const detail::WorkspaceAccess& ws) noexcept {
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
  for (const detail::PackedStep& step : net.steps) {
    if (step.is_float) {
      const detail::PackedDense& layer = net.layers[step.index];
      if (rows == 1) {
        m.kernels->dense_single(layer, in, out, ws.indices());
      } else {
        m.kernels->dense_batch(layer, in, in_stride, out, ws.width(), rows);
      }
    } else {
      const detail::PackedDenseI8& layer = net.layers_i8[step.index];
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

void write_outputs(const detail::PackedNetwork& net, const float* result, std::size_t stride, std::size_t rows,
                   float* y) noexcept {
  for (std::size_t r = 0; r < rows; ++r) {
    const float* src = result + r * stride;
    float* dst = y + r * net.outputs;
    if (net.output_mean.empty()) {
      std::memcpy(dst, src, net.outputs * sizeof(float));
    } else {
      for (std::uint32_t o = 0; o < net.outputs; ++o) {
        const float scaled = src[o] * net.output_std[o];  // a product, then a sum, as the format defines
        dst[o] = scaled + net.output_mean[o];
      }
    }
  }
}

Status check_frame(const Model::Impl& m, std::uint32_t frame) {
  if (frame >= m.database.frames)
    return bad(ErrorCode::OutOfRange, m.name + ": frame " + std::to_string(frame) + " is past the database's " +
                                          std::to_string(m.database.frames) + " frames");
  return Status::success();
}

Status need_database(const Model::Impl& m, const detail::TensorView& t, const char* what) {
  if (!t.present()) return bad(ErrorCode::MissingData, m.name + ": the database has no " + what);
  return Status::success();
}

}  // namespace

Status decompress(const Model& model, Span<const float> x, Span<const float> z, Workspace& ws, Span<float> y) {
  return decompress_batch(model, 1, x, z, ws, y);
}

Status decompress_batch(const Model& model, std::size_t rows, Span<const float> x, Span<const float> z,
                        Workspace& workspace, Span<float> y) {
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = runnable_network(model, NetworkRole::Decompressor);
  if (!net) return net.status();
  const std::size_t xs = m.x_layout.size, zs = m.z_size, ys = m.y_layout.size;
  Status st;
  if (!(st = check_size(x, rows * xs, "x"))) return st;
  if (!(st = check_size(z, rows * zs, "z"))) return st;
  if (!(st = check_size(Span<const float>(y.data(), y.size()), rows * ys, "y"))) return st;
  if (!(st = check_finite(x, "x"))) return st;
  if (!(st = check_finite(z, "z"))) return st;
  if (!(st = check_workspace(workspace, **net))) return st;
  for (std::size_t done = 0; done < rows;) {
    const std::size_t n = std::min(ws.max_batch(), rows - done);
    for (std::size_t r = 0; r < n; ++r) {
      float* row = ws.input() + r * ws.input_stride();
      std::memcpy(row, x.data() + (done + r) * xs, xs * sizeof(float));
      std::memcpy(row + xs, z.data() + (done + r) * zs, zs * sizeof(float));
    }
    const float* result = run_network(m, **net, n, ws);
    write_outputs(**net, result, ws.width(), n, y.data() + done * ys);
    done += n;
  }
  return Status::success();
}

Status decompress_frame(const Model& model, std::uint32_t frame, Workspace& ws, Span<float> y) {
  return decompress_frames(model, Span<const std::uint32_t>(&frame, 1), ws, y);
}

Status decompress_frames(const Model& model, Span<const std::uint32_t> frames, Workspace& workspace, Span<float> y) {
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = runnable_network(model, NetworkRole::Decompressor);
  if (!net) return net.status();
  Status st;
  if (!(st = need_database(m, m.db_x, "features x"))) return st;
  if (!(st = need_database(m, m.db_z, "latents z"))) return st;
  const std::size_t xs = m.x_layout.size, ys = m.y_layout.size;
  if (!(st = check_size(Span<const float>(y.data(), y.size()), frames.size() * ys, "y"))) return st;
  for (std::uint32_t f : frames)
    if (!(st = check_frame(m, f))) return st;
  if (!(st = check_workspace(workspace, **net))) return st;
  for (std::size_t done = 0; done < frames.size();) {
    const std::size_t n = std::min(ws.max_batch(), frames.size() - done);
    for (std::size_t r = 0; r < n; ++r) {
      float* row = ws.input() + r * ws.input_stride();
      read_row(m.db_x, frames[done + r], row);
      read_row(m.db_z, frames[done + r], row + xs);
    }
    const float* result = run_network(m, **net, n, ws);
    write_outputs(**net, result, ws.width(), n, y.data() + done * ys);
    done += n;
  }
  return Status::success();
}

Status evaluate_network(const Model& model, NetworkRole role, Span<const float> input, Workspace& workspace,
                        Span<float> output) {
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = runnable_network(model, role);
  if (!net) return net.status();
  Status st;
  if (!(st = check_size(input, (*net)->inputs, "input"))) return st;
  if (!(st = check_size(Span<const float>(output.data(), output.size()), (*net)->outputs, "output"))) return st;
  if (!(st = check_finite(input, "input"))) return st;
  if (!(st = check_workspace(workspace, **net))) return st;
  std::memcpy(ws.input(), input.data(), input.size() * sizeof(float));
  write_outputs(**net, run_network(m, **net, 1, ws), ws.width(), 1, output.data());
  return Status::success();
}

Status database_features(const Model& model, std::uint32_t frame, Span<float> x) {
  const Model::Impl& m = detail::ModelAccess::impl(model);
  Status st;
  if (!(st = need_database(m, m.db_x, "features x"))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = check_size(Span<const float>(x.data(), x.size()), m.x_layout.size, "x"))) return st;
  read_row(m.db_x, frame, x.data());
  return Status::success();
}

Status database_latent(const Model& model, std::uint32_t frame, Span<float> z) {
  const Model::Impl& m = detail::ModelAccess::impl(model);
  Status st;
  if (!(st = need_database(m, m.db_z, "latents z"))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = check_size(Span<const float>(z.data(), z.size()), m.z_size, "z"))) return st;
  read_row(m.db_z, frame, z.data());
  return Status::success();
}

Status lookup_raw_frame(const Model& raw, std::uint32_t frame, Span<float> y) {
  const Model::Impl& m = detail::ModelAccess::impl(raw);
  Status st;
  if (!(st = need_database(m, m.db_y, "pose vectors y (is this a raw.lmm file?)"))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = check_size(Span<const float>(y.data(), y.size()), m.y_layout.size, "y"))) return st;
  read_row(m.db_y, frame, y.data());
  return Status::success();
}

}  // namespace lmm
