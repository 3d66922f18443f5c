// The loaders' predicates on stored values, heap-free: the full loader's semantic checks
// (format/validate.cpp, through format/validate_util.h) and the micro loader (lib/micro/load.cpp)
// both decide with these, against the bounds of format/bounds.h.
#pragma once

#include <cmath>
#include <cstdint>

#include "format/bounds.h"
#include "lmm_generated.h"

namespace lmm::detail {

// A vector's length, 0 when it is absent.
template <class T>
std::uint64_t length(const flatbuffers::Vector<T>* v) noexcept {
  return v ? v->size() : 0;
}

// How many values a tensor stores, in the vector its dtype uses (0 for an unknown dtype).
inline std::uint64_t stored_values(const fb::Tensor* t) noexcept {
  switch (t->dtype()) {
    case fb::DType_F32: return length(t->f32());
    case fb::DType_F16: return length(t->f16());
    case fb::DType_I8:
    case fb::DType_I4: return length(t->i8());
  }
  return 0;
}

// First index whose value is NaN or infinite, or -1.
inline std::int64_t first_non_finite(const float* v, std::uint64_t n) noexcept {
  for (std::uint64_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return static_cast<std::int64_t>(i);
  return -1;
}

// A scale or standard deviation within bounds.h's range (NaN is not).
inline bool scale_in_bounds(float s) noexcept { return s >= kMinScale && s <= kMaxScale; }

// First index whose value is not finite or above kMaxOffset in magnitude, or -1.
inline std::int64_t first_out_of_bounds(const float* v, std::uint64_t n) noexcept {
  for (std::uint64_t i = 0; i < n; ++i)
    if (!(std::fabs(v[i]) <= kMaxOffset)) return static_cast<std::int64_t>(i);
  return -1;
}

}  // namespace lmm::detail
