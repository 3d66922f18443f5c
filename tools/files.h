// Whole files for the tools: read one, or write one so that nothing half-written is ever left at
// its path (a temporary beside it, renamed into place).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "lmm/status.h"

namespace lmm::tools {

// Appends the whole file at `path` to `out`; false when it cannot be opened or read, or is not
// a regular file.
bool read_file(const std::string& path, std::vector<std::uint8_t>* out);

// Whether two paths are the same string or name the same existing file (a link, another
// spelling): a tool refuses to write over its inputs.
bool same_file(const std::string& a, const std::string& b);

// Writes `path` through PATH.tmp<pid> (created exclusively, so a stale one or a link is never
// followed) renamed over it once `write` succeeds and the file is closed. On any failure the
// temporary is removed, `path` is left as it was, and the Status names the file. A `path` that
// exists and is not a regular file (a device, a FIFO, a directory) is refused untouched.
Status write_file_atomically(const std::string& path, const std::function<Status(std::FILE*)>& write);

}  // namespace lmm::tools
