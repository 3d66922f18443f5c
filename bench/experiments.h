// Controlled experiments behind the kernels' limits (bench/experiments.cpp): one int8 layer of
// the decompressor at a time, on weights that live in L2 and on a cut of them that fits in L1,
// batch tiles alone, and the read bandwidth of the access pattern the single-pose kernel uses.
#pragma once

#include <cstddef>
#include <vector>

#include "lmm/kernel_path.h"
#include "lmm/model.h"

namespace lmm::bench {

struct PathModel {
  KernelPath path;
  const Model* model;  // loaded for `path`
};

// Registers experiment/... cases for the int8 decompressor of each model (one per kernel path),
// the single-pose ones on `single_paths` only. `buffer` (at least buffer_floats, 64-byte aligned)
// is the read-bandwidth cases' memory.
void register_kernel_experiments(const std::vector<PathModel>& int8_models, const std::vector<KernelPath>& single_paths,
                                 const float* buffer, std::size_t buffer_floats);

// Registers experiment/float_layer/... cases for the float32 decompressor of each model: its layers
// that skip zero inputs, with `nonzero_fraction` of the inputs non-zero (the network's measured
// share) at random places or all first, and with none zero.
void register_float_experiments(const std::vector<PathModel>& float_models, double nonzero_fraction);

}  // namespace lmm::bench
