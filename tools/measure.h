// The figures the tools and the benchmarks report, defined once: the study's byte counts and
// compression ratio, percentiles as numpy computes them, and the degree conversion.
#pragma once

#include <cstddef>
#include <vector>

#include "lmm/model.h"

namespace lmm::tools {

inline constexpr double kDegreesPerRadian = 57.295779513082320876798;  // 180 / pi

// Bytes of the study's compression ratio: the raw database (x + y) against the decompressor's
// parameters plus the compressed database (x + z). Absent tensors count 0.
struct Storage {
  double raw_bytes = 0.0;
  double model_bytes = 0.0;
  double database_bytes = 0.0;    // features x + latents (z per frame, or keys) + pose corrections
  double latent_bytes = 0.0;      // the latents' share of database_bytes
  double correction_bytes = 0.0;  // the pose corrections' share of database_bytes
  // Model plus compressed database.
  double compressed_bytes() const noexcept { return model_bytes + database_bytes; }
  // Raw over compressed.
  double ratio() const noexcept { return raw_bytes / compressed_bytes(); }
};

// MODEL's decompressor and database x, z against RAW's x, y.
Storage storage(const NetworkInfo& decompressor, const DatabaseInfo& model, const DatabaseInfo& raw) noexcept;

// numpy.percentile's default (linear interpolation between the closest ranks); 0 for no values.
double percentile(std::vector<float> values, double p);

}  // namespace lmm::tools
