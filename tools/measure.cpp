#include "measure.h"

#include <algorithm>
#include <cmath>

namespace lmm::tools {
namespace {

double bytes_of(const TensorInfo& t) noexcept { return t.present ? double(t.bytes) : 0.0; }

}  // namespace

Storage storage(const NetworkInfo& decompressor, const DatabaseInfo& model, const DatabaseInfo& raw) noexcept {
  Storage s;
  s.raw_bytes = bytes_of(raw.x) + bytes_of(raw.y);
  s.model_bytes = double(decompressor.parameter_bytes);
  s.latent_bytes = bytes_of(model.z) + (model.z_keys.present ? double(model.z_keys.bytes) : 0.0);
  s.correction_bytes = model.y_corrections.present ? double(model.y_corrections.bytes) : 0.0;
  s.database_bytes = bytes_of(model.x) + s.latent_bytes + s.correction_bytes;
  return s;
}

double percentile(std::vector<float> v, double p) {
  if (v.empty()) return 0.0;
  const double rank = p / 100.0 * double(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double a = v[lo];
  double b = a;
  if (hi != lo) b = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(lo) + 1, v.end());
  return a + (b - a) * (rank - double(lo));
}

}  // namespace lmm::tools
