// Small enumerations shared by the model description (lmm/model.h) and the kernels, which need
// nothing else of a model.
#pragma once

#include "lmm/export.h"

namespace lmm {

// A layer's activation function.
enum class Activation { None, ReLU, ELU };
// What a network of the model file computes (schemas/lmm.fbs).
enum class NetworkRole { Compressor, Decompressor, Stepper, Projector };
// How many roles there are: the size of tables indexed by NetworkRole.
inline constexpr int kNetworkRoleCount = 4;

// "none", "relu", "elu".
LMM_API const char* activation_name(Activation activation) noexcept;
// "compressor", "decompressor", "stepper", "projector".
LMM_API const char* network_role_name(NetworkRole role) noexcept;

}  // namespace lmm
