// What the semantic checks share (validate.cpp, keys.cpp): the error they return, and (from
// format/predicates.h, which the micro loader shares too) the predicates on values.
#pragma once

#include <cmath>
#include <cstdint>
#include <sstream>

#include "format/bounds.h"
#include "format/predicates.h"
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

// Streams what a scale check expects, for its message.
struct ScaleRange {};
inline std::ostream& operator<<(std::ostream& s, ScaleRange) {
  return s << "a number in [" << kMinScale << ", " << kMaxScale << "]";
}

}  // namespace lmm::detail
