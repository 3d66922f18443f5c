#include "files.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace lmm::tools {

bool same_file(const std::string& a, const std::string& b) {
  if (a == b) return true;
  struct stat sa, sb;
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

bool read_file(const std::string& path, std::vector<std::uint8_t>* out) {
  struct stat st;  // a FIFO or a device would block the read or never end it
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  std::uint8_t buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->insert(out->end(), buf, buf + n);
  const bool ok = !std::ferror(f);
  std::fclose(f);
  return ok;
}

Status write_file_atomically(const std::string& path, const std::function<Status(std::FILE*)>& write) {
  // The rename would replace whatever is there: a device node, a FIFO, a directory's entry.
  struct stat st_path;
  if (::stat(path.c_str(), &st_path) == 0 && !S_ISREG(st_path.st_mode))
    return Status(ErrorCode::IoError, path + ": exists and is not a regular file; refusing to replace it");
  const std::string tmp = path + ".tmp" + std::to_string(static_cast<long>(::getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wbx");
  if (!f) return Status(ErrorCode::IoError, "cannot write " + tmp + ": " + std::strerror(errno));
  Status st = write(f);
  if (std::fclose(f) != 0 && st) st = Status(ErrorCode::IoError, "write error on " + tmp + ": " + std::strerror(errno));
  if (st && std::rename(tmp.c_str(), path.c_str()) != 0)
    st = Status(ErrorCode::IoError, "cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
  if (!st) std::remove(tmp.c_str());
  return st;
}

}  // namespace lmm::tools
