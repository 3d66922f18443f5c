// The reference evaluator: networks computed straight from the file's tensors, with no packing,
// no folding and no SIMD: float layers in double precision, int8 layers with exactly the integer
// arithmetic the format defines. It is the oracle the kernels are tested against; it allocates
// and is slow, so keep it out of hot paths.
#pragma once

#include "lmm/export.h"
#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm {

LMM_API Status reference_evaluate(const Model& model, NetworkRole role, Span<const float> input, Span<float> output);

}  // namespace lmm
