// Learned motion matching's other two networks: the Stepper, which advances a character's
// features x and latent z by one frame, and the Projector, which finds the (x, z) a query of
// features x^ is nearest to. They run on the same kernels and workspace as the decompressor. No
// call allocates; each checks its spans and reports misuse as a Status (nothing is written to
// the outputs on such an error). A result that overflowed float32 (finite inputs far outside the
// training data) is NonFinite, as in decompress.h; the outputs then hold it.
#pragma once

#include <cstddef>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/workspace.h"

namespace lmm {

// One frame of the Stepper: (dx, dz) = Stepper(x (feature_size), z (latent_size)), then
// x_next = x + dx and z_next = z + dz (the network gives the per-frame delta). x_next may be x
// and z_next may be z (stepping in place). NaN or infinite values in x or z are refused with
// InvalidArgument; a model without a stepper gives MissingData.
LMM_API Status step(const Model& model, Span<const float> x, Span<const float> z, Workspace& ws, Span<float> x_next,
                    Span<float> z_next);

// `rows` characters at once: x and x_next are rows x feature_size, z and z_next rows x
// latent_size, all row-major. As in step, x_next may be x and z_next may be z (other overlaps
// of inputs and outputs are not supported).
LMM_API Status step_batch(const Model& model, std::size_t rows, Span<const float> x, Span<const float> z, Workspace& ws,
                          Span<float> x_next, Span<float> z_next);

// (x_out (feature_size), z_out (latent_size)) = Projector(query (feature_size)): the features
// and latent of the database frame nearest the query, as the network learned them. x_out may be
// query. NaN or infinite values in the query are refused with InvalidArgument; a model without
// a projector gives MissingData.
LMM_API Status project(const Model& model, Span<const float> query, Workspace& ws, Span<float> x_out,
                       Span<float> z_out);

// `rows` queries at once: query and x_out are rows x feature_size, z_out rows x latent_size, all
// row-major. As in project, x_out may be query (other overlaps are not supported).
LMM_API Status project_batch(const Model& model, std::size_t rows, Span<const float> query, Workspace& ws,
                             Span<float> x_out, Span<float> z_out);

}  // namespace lmm
