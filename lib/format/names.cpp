// The names of the public enumerations, for messages and tools. Heap-free: compiled into the full
// library and into the micro runtime (lib/micro), which share these enumerations.
#include "lmm/error_code.h"
#include "lmm/types.h"

namespace lmm {

const char* dtype_name(DType dtype) noexcept {
  switch (dtype) {
    case DType::F32: return "float32";
    case DType::F16: return "float16";
    case DType::I8: return "int8";
    case DType::I4: return "int4";
  }
  return "unknown";
}

const char* activation_name(Activation activation) noexcept {
  switch (activation) {
    case Activation::None: return "none";
    case Activation::ReLU: return "relu";
    case Activation::ELU: return "elu";
  }
  return "unknown";
}

const char* network_role_name(NetworkRole role) noexcept {
  switch (role) {
    case NetworkRole::Compressor: return "compressor";
    case NetworkRole::Decompressor: return "decompressor";
    case NetworkRole::Stepper: return "stepper";
    case NetworkRole::Projector: return "projector";
  }
  return "unknown";
}

const char* error_code_name(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::Ok: return "ok";
    case ErrorCode::IoError: return "io_error";
    case ErrorCode::Truncated: return "truncated";
    case ErrorCode::WrongIdentifier: return "wrong_identifier";
    case ErrorCode::UnsupportedVersion: return "unsupported_version";
    case ErrorCode::CorruptFile: return "corrupt_file";
    case ErrorCode::InvalidModel: return "invalid_model";
    case ErrorCode::MissingData: return "missing_data";
    case ErrorCode::InvalidArgument: return "invalid_argument";
    case ErrorCode::OutOfRange: return "out_of_range";
    case ErrorCode::WorkspaceTooSmall: return "workspace_too_small";
    case ErrorCode::Unsupported: return "unsupported";
    case ErrorCode::NonFinite: return "non_finite";
  }
  return "unknown";
}

}  // namespace lmm
