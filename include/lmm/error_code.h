// What went wrong, as a code: the part of every error that needs no heap. lmm/status.h pairs it
// with a message (Status); the micro runtime (lmm/micro.h) with a static one.
#pragma once

#include "lmm/export.h"

namespace lmm {

enum class ErrorCode : int {
  Ok = 0,
  IoError,             // the file could not be opened or read
  Truncated,           // fewer bytes than a model needs (includes an empty file)
  WrongIdentifier,     // not an lmm file
  UnsupportedVersion,  // written by a newer lmm than this runtime
  CorruptFile,         // the FlatBuffers verifier rejected the bytes
  InvalidModel,        // well-formed bytes whose contents are inconsistent (sizes, NaN, scales)
  MissingData,         // the model lacks what the call needs (a network, a database tensor)
  InvalidArgument,     // a caller-given span has the wrong size, or a value is NaN/inf
  OutOfRange,          // a frame index past the database
  WorkspaceTooSmall,   // the workspace was built for another model or a smaller batch
  Unsupported,         // a kernel path this build or this CPU does not have
  NonFinite,           // a finite input gave a result that is not (it overflowed float32): the
                       // input is far outside what the model was trained on
};

// "ok", "io_error", "truncated", ...: the code's name in lower case.
LMM_API const char* error_code_name(ErrorCode code) noexcept;

}  // namespace lmm
