#include "matching/matcher.h"

#include <cstring>
#include <string>

#include "lmm_layouts.h"

namespace lmm::detail {

Status matcher_weights(const Layout& x_layout, const std::string& who, Span<float> weights) {
  if (weights.size() != x_layout.size)
    return Status(ErrorCode::InvalidArgument, "matcher_weights: needs " + std::to_string(x_layout.size) + " values");
  for (float& w : weights) w = 0.0f;
  for (const Segment& s : x_layout.segments) {
    const layouts::SegmentRule* rule = nullptr;
    for (const layouts::SegmentRule& r : layouts::kFeature)
      if (s.name == r.name) rule = &r;
    if (!rule)
      return Status(ErrorCode::InvalidModel,
                    who + ": feature segment '" + s.name + "' has no matcher weight in schemas/layouts.json");
    for (std::uint32_t i = 0; i < s.size && s.offset + i < weights.size(); ++i)
      weights[s.offset + i] = rule->matcher_weight;
  }
  return Status::success();
}

}  // namespace lmm::detail
