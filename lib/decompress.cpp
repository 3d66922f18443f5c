// The decompression calls and the database reads: argument checks and the staging of the
// network input; the network runs through network.h's run_rows. Nothing here allocates.
#include "lmm/decompress.h"

#include <cstring>
#include <string>

#include "format/model_access.h"
#include "kernels/int8_rules.h"
#include "network.h"
#include "util/bits.h"

namespace lmm {

namespace {

Status bad(ErrorCode code, const std::string& message) { return Status(code, message); }

// Asks the cache for row `frame` of `t`: a batch's frames are random rows of a large database,
// and fetched a few rows ahead their misses overlap instead of stalling one by one.
void prefetch_row(const detail::TensorView& t, std::uint32_t frame) noexcept {
  if (!t.present() || t.cols == 0) return;
  std::size_t bytes = t.cols;
  switch (t.dtype) {
    case DType::F32: bytes = std::size_t(t.cols) * 4; break;
    case DType::F16: bytes = std::size_t(t.cols) * 2; break;
    case DType::I8: break;
    case DType::I4: bytes = (t.cols + 1) / 2; break;
  }
  const char* row = static_cast<const char*>(t.data) + std::size_t(frame) * bytes;
  for (std::size_t o = 0; o < bytes; o += 64) detail::prefetch_read(row + o);
  detail::prefetch_read(row + bytes - 1);
}

// How many frames ahead decompress_frames fetches (about the misses a core keeps in flight).
constexpr std::size_t kPrefetchFrames = 8;

// The latent of database frame `frame`: from the keys, or its stored row.
void read_latent(const Model::Impl& m, std::uint32_t frame, float* dst) noexcept {
  if (m.db_keys.present())
    detail::keyed_latent(m.db_keys, frame, dst);
  else
    detail::read_row(m.db_z, frame, dst);
}

Status need_latents(const Model::Impl& m) {
  if (!m.database.has_latents()) return bad(ErrorCode::MissingData, m.name + ": the database has no latents z");
  return Status::success();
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
  if (Status loaded = detail::ModelAccess::check_loaded(model, "decompress_batch"); !loaded) return loaded;
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = detail::runnable_network(model, NetworkRole::Decompressor);
  if (!net) return net.status();
  const std::uint32_t xs = m.x_layout.size, zs = m.z_size, ys = m.y_layout.size;
  Status st;
  if (!(st = detail::check_rows(x, rows, xs, "x"))) return st;
  if (!(st = detail::check_rows(z, rows, zs, "z"))) return st;
  if (!(st = detail::check_rows(Span<const float>(y.data(), y.size()), rows, ys, "y"))) return st;
  if (!(st = detail::check_finite(x, "x"))) return st;
  if (!(st = detail::check_finite(z, "z"))) return st;
  if (!(st = detail::check_workspace(workspace, **net))) return st;
  detail::run_rows(
      m, **net, rows, ws,
      [&](std::size_t r, float* in) {
        std::memcpy(in, x.data() + r * xs, xs * sizeof(float));
        std::memcpy(in + xs, z.data() + r * zs, zs * sizeof(float));
      },
      [&](std::size_t first, std::size_t n, const float* result) {
        detail::write_outputs(**net, result, ws.width(), n, 0, ys, y.data() + first * ys);
      });
  return detail::check_result(m, Span<const float>(y.data(), y.size()), ys, "y");
}

Status decompress_frame(const Model& model, std::uint32_t frame, Workspace& ws, Span<float> y) {
  return decompress_frames(model, Span<const std::uint32_t>(&frame, 1), ws, y);
}

Status decompress_frames(const Model& model, Span<const std::uint32_t> frames, Workspace& workspace, Span<float> y) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "decompress_frames"); !loaded) return loaded;
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = detail::runnable_network(model, NetworkRole::Decompressor);
  if (!net) return net.status();
  Status st;
  if (!(st = need_database(m, m.db_x, "features x"))) return st;
  if (!(st = need_latents(m))) return st;
  const std::uint32_t xs = m.x_layout.size, ys = m.y_layout.size;
  if (!(st = detail::check_rows(Span<const float>(y.data(), y.size()), frames.size(), ys, "y"))) return st;
  for (std::uint32_t f : frames)
    if (!(st = check_frame(m, f))) return st;
  if (!(st = detail::check_workspace(workspace, **net))) return st;
  detail::run_rows(
      m, **net, frames.size(), ws,
      [&](std::size_t r, float* in) {
        if (r + kPrefetchFrames < frames.size()) {
          prefetch_row(m.db_x, frames[r + kPrefetchFrames]);
          prefetch_row(m.db_z, frames[r + kPrefetchFrames]);
        }
        detail::read_row(m.db_x, frames[r], in);
        read_latent(m, frames[r], in + xs);
      },
      [&](std::size_t first, std::size_t n, const float* result) {
        detail::write_outputs(**net, result, ws.width(), n, 0, ys, y.data() + first * ys);
        for (std::size_t r = first; r < first + n; ++r)
          detail::correct_pose(m.db_corrections, frames[r], y.data() + r * ys);
      });
  return detail::check_result(m, Span<const float>(y.data(), y.size()), ys, "y");
}

Status evaluate_network(const Model& model, NetworkRole role, Span<const float> input, Workspace& workspace,
                        Span<float> output) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "evaluate_network"); !loaded) return loaded;
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = detail::runnable_network(model, role);
  if (!net) return net.status();
  Status st;
  if (!(st = detail::check_size(input, (*net)->inputs, "input"))) return st;
  if (!(st = detail::check_size(Span<const float>(output.data(), output.size()), (*net)->outputs, "output"))) return st;
  if (!(st = detail::check_finite(input, "input"))) return st;
  if (!(st = detail::check_workspace(workspace, **net))) return st;
  detail::run_rows(
      m, **net, 1, ws, [&](std::size_t, float* in) { std::memcpy(in, input.data(), input.size() * sizeof(float)); },
      [&](std::size_t, std::size_t, const float* result) {
        detail::write_outputs(**net, result, ws.width(), 1, 0, (*net)->outputs, output.data());
      });
  return detail::check_result(m, Span<const float>(output.data(), output.size()), output.size(), "output");
}

Status database_features(const Model& model, std::uint32_t frame, Span<float> x) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "database_features"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(model);
  Status st;
  if (!(st = need_database(m, m.db_x, "features x"))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = detail::check_size(Span<const float>(x.data(), x.size()), m.x_layout.size, "x"))) return st;
  detail::read_row(m.db_x, frame, x.data());
  return Status::success();
}

Status database_latent(const Model& model, std::uint32_t frame, Span<float> z) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "database_latent"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(model);
  Status st;
  if (!(st = need_latents(m))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = detail::check_size(Span<const float>(z.data(), z.size()), m.z_size, "z"))) return st;
  read_latent(m, frame, z.data());
  return Status::success();
}

Status lookup_raw_frame(const Model& raw, std::uint32_t frame, Span<float> y) {
  if (Status loaded = detail::ModelAccess::check_loaded(raw, "lookup_raw_frame"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(raw);
  Status st;
  if (!(st = need_database(m, m.db_y, "pose vectors y (is this a raw.lmm file?)"))) return st;
  if (!(st = check_frame(m, frame))) return st;
  if (!(st = detail::check_size(Span<const float>(y.data(), y.size()), m.y_layout.size, "y"))) return st;
  detail::read_row(m.db_y, frame, y.data());
  return Status::success();
}

}  // namespace lmm
