// The library's version, from the generated lmm/version.h (VERSION is the one source).
#include "lmm/version.h"

namespace lmm {

Version version() noexcept { return Version{LMM_VERSION_MAJOR, LMM_VERSION_MINOR, LMM_VERSION_PATCH}; }

const char* version_string() noexcept { return LMM_VERSION_STRING; }

}  // namespace lmm
