// What the semantic checks share (validate.cpp, keys.cpp): the error they return and small
// readers of FlatBuffers vectors.
#pragma once

#include <cmath>
#include <cstdint>
#include <sstream>

#include "format/bounds.h"
#include "lmm/status.h"
#include "lmm_generated.h"

namespace lmm::detail {

// An InvalidModel status whose message is the parts streamed one after another.
template <class... Parts>
Status invalid(const Parts&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  return Status(ErrorCode::InvalidModel, s.str());
}

// A vector's length, 0 when it is absent.
template <class T>
std::uint64_t length(const flatbuffers::Vector<T>* v) noexcept {
  return v ? v->size() : 0;
}

// First index whose value is NaN or infinite, or -1.
inline std::int64_t first_non_finite(const float* v, std::uint64_t n) noexcept {
  for (std::uint64_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return static_cast<std::int64_t>(i);
  return -1;
}

// A scale or standard deviation within bounds.h's range (NaN is not).
inline bool scale_in_bounds(float s) noexcept { return s >= kMinScale && s <= kMaxScale; }

// Streams what a scale check expects, for its message.
struct ScaleRange {};
inline std::ostream& operator<<(std::ostream& s, ScaleRange) {
  return s << "a number in [" << kMinScale << ", " << kMaxScale << "]";
}

// First index whose value is not finite or above kMaxOffset in magnitude, or -1.
inline std::int64_t first_out_of_bounds(const float* v, std::uint64_t n) noexcept {
  for (std::uint64_t i = 0; i < n; ++i)
    if (!(std::fabs(v[i]) <= kMaxOffset)) return static_cast<std::int64_t>(i);
  return -1;
}

}  // namespace lmm::detail
