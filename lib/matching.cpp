// The Stepper and the Projector: argument checks and the staging of their inputs; the networks
// run through network.h's run_rows, as the decompressor's does. Nothing here allocates.
#include "lmm/matching.h"

#include <cstring>

#include "format/model_access.h"
#include "network.h"

namespace lmm {

Status step(const Model& model, Span<const float> x, Span<const float> z, Workspace& ws, Span<float> x_next,
            Span<float> z_next) {
  return step_batch(model, 1, x, z, ws, x_next, z_next);
}

Status step_batch(const Model& model, std::size_t rows, Span<const float> x, Span<const float> z, Workspace& workspace,
                  Span<float> x_next, Span<float> z_next) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "step"); !loaded) return loaded;
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = detail::runnable_network(model, NetworkRole::Stepper);
  if (!net) return net.status();
  const std::uint32_t xs = m.x_layout.size, zs = m.z_size;
  Status st;
  if (!(st = detail::check_rows(x, rows, xs, "x"))) return st;
  if (!(st = detail::check_rows(z, rows, zs, "z"))) return st;
  if (!(st = detail::check_rows(Span<const float>(x_next.data(), x_next.size()), rows, xs, "x_next"))) return st;
  if (!(st = detail::check_rows(Span<const float>(z_next.data(), z_next.size()), rows, zs, "z_next"))) return st;
  if (!(st = detail::check_finite(x, "x"))) return st;
  if (!(st = detail::check_finite(z, "z"))) return st;
  if (!(st = detail::check_workspace(workspace, **net))) return st;
  const detail::PackedNetwork& stepper = **net;
  detail::run_rows(
      m, stepper, rows, ws,
      [&](std::size_t r, float* in) {
        std::memcpy(in, x.data() + r * xs, xs * sizeof(float));
        std::memcpy(in + xs, z.data() + r * zs, zs * sizeof(float));
      },
      [&](std::size_t first, std::size_t n, const float* result) {
        // The deltas are added to the staged copies of x and z, so the outputs may be the inputs.
        for (std::size_t r = 0; r < n; ++r) {
          const float* delta = result + r * ws.width();
          const float* in = ws.input() + r * ws.input_stride();
          float* xn = x_next.data() + (first + r) * xs;
          float* zn = z_next.data() + (first + r) * zs;
          for (std::uint32_t i = 0; i < xs; ++i) xn[i] = in[i] + detail::denormalised(stepper, delta, i);
          for (std::uint32_t j = 0; j < zs; ++j) zn[j] = in[xs + j] + detail::denormalised(stepper, delta, xs + j);
        }
      });
  if (!(st = detail::check_result(m, Span<const float>(x_next.data(), x_next.size()), xs, "x_next"))) return st;
  return detail::check_result(m, Span<const float>(z_next.data(), z_next.size()), zs, "z_next");
}

Status project(const Model& model, Span<const float> query, Workspace& ws, Span<float> x_out, Span<float> z_out) {
  return project_batch(model, 1, query, ws, x_out, z_out);
}

Status project_batch(const Model& model, std::size_t rows, Span<const float> query, Workspace& workspace,
                     Span<float> x_out, Span<float> z_out) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "project"); !loaded) return loaded;
  const detail::WorkspaceAccess ws(workspace);
  const Model::Impl& m = detail::ModelAccess::impl(model);
  auto net = detail::runnable_network(model, NetworkRole::Projector);
  if (!net) return net.status();
  const std::uint32_t xs = m.x_layout.size, zs = m.z_size;
  Status st;
  if (!(st = detail::check_rows(query, rows, xs, "query"))) return st;
  if (!(st = detail::check_rows(Span<const float>(x_out.data(), x_out.size()), rows, xs, "x_out"))) return st;
  if (!(st = detail::check_rows(Span<const float>(z_out.data(), z_out.size()), rows, zs, "z_out"))) return st;
  if (!(st = detail::check_finite(query, "query"))) return st;
  if (!(st = detail::check_workspace(workspace, **net))) return st;
  const detail::PackedNetwork& projector = **net;
  detail::run_rows(
      m, projector, rows, ws,
      [&](std::size_t r, float* in) { std::memcpy(in, query.data() + r * xs, xs * sizeof(float)); },
      [&](std::size_t first, std::size_t n, const float* result) {
        detail::write_outputs(projector, result, ws.width(), n, 0, xs, x_out.data() + first * xs);
        detail::write_outputs(projector, result, ws.width(), n, xs, zs, z_out.data() + first * zs);
      });
  if (!(st = detail::check_result(m, Span<const float>(x_out.data(), x_out.size()), xs, "x_out"))) return st;
  return detail::check_result(m, Span<const float>(z_out.data(), z_out.size()), zs, "z_out");
}

}  // namespace lmm
