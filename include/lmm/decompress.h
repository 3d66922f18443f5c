// Rebuilding pose vectors y from features x and latents z with the model's Decompressor, and
// the raw baseline lookup. No call allocates; each checks its spans and reports misuse as a
// Status (nothing is written to `y` on such an error). Finite inputs far outside the data the
// model was trained on can overflow float32: a result with a NaN or infinite value is returned
// as NonFinite (naming the row and value), never as ok; `y` then holds it and is not to be used.
#pragma once

#include <cstddef>
#include <cstdint>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/workspace.h"

namespace lmm {

// y (pose_size) = Decompressor(x (feature_size), z (latent_size)). NaN or infinite values in x
// or z are refused with InvalidArgument.
LMM_API Status decompress(const Model& model, Span<const float> x, Span<const float> z, Workspace& ws, Span<float> y);

// y = Decompressor(x, z) of database frame `frame` (x and z read from the model's database, in
// whatever dtype they are stored; z interpolated between keys where the database stores keys), plus
// the frame's stored correction where it has one.
LMM_API Status decompress_frame(const Model& model, std::uint32_t frame, Workspace& ws, Span<float> y);

// `rows` characters at once: x is rows x feature_size, z rows x latent_size, y rows x pose_size,
// all row-major.
LMM_API Status decompress_batch(const Model& model, std::size_t rows, Span<const float> x, Span<const float> z,
                                Workspace& ws, Span<float> y);

// The frames given, at once: y is frames.size() x pose_size.
LMM_API Status decompress_frames(const Model& model, Span<const std::uint32_t> frames, Workspace& ws, Span<float> y);

// Any float network of the model (input and output in the network's own units).
LMM_API Status evaluate_network(const Model& model, NetworkRole role, Span<const float> input, Workspace& ws,
                                Span<float> output);

// Database rows, dequantised to float: x (feature_size), z (latent_size), y (pose_size; raw files).
LMM_API Status database_features(const Model& model, std::uint32_t frame, Span<float> x);
LMM_API Status database_latent(const Model& model, std::uint32_t frame, Span<float> z);
// The raw baseline: frame `frame` of a raw pose database (raw.lmm).
LMM_API Status lookup_raw_frame(const Model& raw, std::uint32_t frame, Span<float> y);

}  // namespace lmm
