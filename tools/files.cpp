#include "files.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#if defined(_WIN32)
#include <fcntl.h>
#include <io.h>
#include <process.h>  // _getpid
#include <sys/stat.h>
#else
#include <unistd.h>
#endif

#include "util/file.h"

namespace lmm::tools {
namespace {

// A std::filesystem path for a UTF-8 path; false (Windows only) when it is not UTF-8.
bool fs_path(const std::string& utf8, std::filesystem::path* out) {
#if defined(_WIN32)
  std::wstring wide;
  if (!detail::utf8_to_utf16(utf8, &wide)) return false;
  *out = std::filesystem::path(wide);
#else
  *out = std::filesystem::path(utf8);
#endif
  return true;
}

// Creates `path` for writing, binary, failing when it exists (so a stale file or a link there is
// never followed). Windows' C runtime (MinGW's msvcrt) has no fopen "x" mode: open(O_EXCL) it is.
std::FILE* create_new(const std::string& path) {
#if defined(_WIN32)
  std::wstring wide;
  if (!detail::utf8_to_utf16(path, &wide)) {
    errno = EILSEQ;
    return nullptr;
  }
  const int fd = ::_wopen(wide.c_str(), _O_WRONLY | _O_CREAT | _O_EXCL | _O_BINARY, _S_IREAD | _S_IWRITE);
  if (fd < 0) return nullptr;
  std::FILE* f = ::_fdopen(fd, "wb");
  if (!f) ::_close(fd);
  return f;
#else
  return detail::open_file(path, "wbx");
#endif
}

long process_id() {
#if defined(_WIN32)
  return static_cast<long>(::_getpid());
#else
  return static_cast<long>(::getpid());
#endif
}

}  // namespace

bool same_file(const std::string& a, const std::string& b) {
  if (a == b) return true;
  // std::filesystem compares device and inode on POSIX, and the volume and file index on
  // Windows, whose stat() has no inode numbers (st_ino is always 0 there).
  std::filesystem::path pa, pb;
  if (!fs_path(a, &pa) || !fs_path(b, &pb)) return false;
  std::error_code ec;
  return std::filesystem::equivalent(pa, pb, ec) && !ec;
}

bool read_file(const std::string& path, std::vector<std::uint8_t>* out) {
  // A FIFO or a device would block the read or never end it.
  const detail::FileStatus st = detail::file_status(path);
  if (st.error != 0 || !st.regular) return false;
  std::FILE* f = detail::open_file(path, "rb");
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
  const detail::FileStatus existing = detail::file_status(path);
  if (existing.error == 0 && !existing.regular)
    return Status(ErrorCode::IoError, path + ": exists and is not a regular file; refusing to replace it");
  if (existing.error == EILSEQ) return Status(ErrorCode::IoError, path + ": the path is not valid UTF-8");
  const std::string tmp = path + ".tmp" + std::to_string(process_id());
  std::FILE* f = create_new(tmp);
  if (!f) return Status(ErrorCode::IoError, "cannot write " + tmp + ": " + std::strerror(errno));
  Status st = write(f);
  if (std::fclose(f) != 0 && st) st = Status(ErrorCode::IoError, "write error on " + tmp + ": " + std::strerror(errno));
  if (st) {
    // std::filesystem::rename replaces an existing file on Windows too (MoveFileEx), where
    // std::rename refuses to.
    std::filesystem::path from, to;
    std::error_code ec;
    if (fs_path(tmp, &from) && fs_path(path, &to)) std::filesystem::rename(from, to, ec);
    if (ec) st = Status(ErrorCode::IoError, "cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
  if (!st) {
    std::filesystem::path p;
    std::error_code ec;
    if (fs_path(tmp, &p)) std::filesystem::remove(p, ec);
  }
  return st;
}

}  // namespace lmm::tools
