// Small enumerations and constants shared by the model description (lmm/model.h), the kernels
// and the heap-free micro runtime (lmm/micro.h), which need nothing else of a model.
#pragma once

#include <cstdint>

#include "lmm/export.h"

namespace lmm {

// The newest format this runtime reads; files with a larger format_version are refused.
// Version 2 added latents at key frames (Database.z_keys); version 1 files read as before.
constexpr std::uint32_t kFormatVersion = 2;

// How a tensor's values are stored.
enum class DType { F32, F16, I8, I4 };

// "float32", "float16", "int8", "int4".
LMM_API const char* dtype_name(DType dtype) noexcept;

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
