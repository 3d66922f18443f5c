// The matcher's weights per feature dimension, from the one table (schemas/layouts.json via the
// generated lmm_layouts.h): the search index and learned characters weigh features the same.
#pragma once

#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm::detail {

// weights[i] = the matcher weight of the x segment holding dimension i (weights has
// x_layout.size values). InvalidModel, prefixed by `who`, naming a segment the table does not know.
Status matcher_weights(const Layout& x_layout, const std::string& who, Span<float> weights);

}  // namespace lmm::detail
