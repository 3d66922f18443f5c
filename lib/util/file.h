// Files named by UTF-8 paths on every platform. POSIX takes the bytes as they are; Windows'
// narrow C functions (fopen, stat) read a path in the ANSI code page, so a name outside it
// (Cyrillic, CJK, an emoji) would not open: there the path becomes UTF-16 for _wfopen/_wstat64.
// The 64-bit stat also keeps sizes above 2 GiB, which Windows' `long` st_size cuts.
#pragma once

#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <string>

#if defined(_WIN32)
#include <stdio.h>  // _wfopen
#endif

namespace lmm::detail {

#if defined(_WIN32)
// UTF-8 to UTF-16; false for bytes that are not UTF-8 (stray continuation bytes, overlong forms,
// surrogates, code points above U+10FFFF, a truncated sequence).
inline bool utf8_to_utf16(const std::string& in, std::wstring* out) {
  out->clear();
  out->reserve(in.size());
  for (std::size_t i = 0; i < in.size();) {
    const auto lead = static_cast<unsigned char>(in[i]);
    std::size_t extra = 0;
    char32_t cp = 0;
    if (lead < 0x80) {
      cp = lead;
    } else if ((lead & 0xE0) == 0xC0) {
      extra = 1;
      cp = lead & 0x1F;
    } else if ((lead & 0xF0) == 0xE0) {
      extra = 2;
      cp = lead & 0x0F;
    } else if ((lead & 0xF8) == 0xF0) {
      extra = 3;
      cp = lead & 0x07;
    } else {
      return false;
    }
    if (in.size() - i <= extra) return false;
    for (std::size_t k = 1; k <= extra; ++k) {
      const auto next = static_cast<unsigned char>(in[i + k]);
      if ((next & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (next & 0x3F);
    }
    static constexpr char32_t kSmallest[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kSmallest[extra] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    if (cp >= 0x10000) {
      out->push_back(static_cast<wchar_t>(0xD800 + ((cp - 0x10000) >> 10)));
      out->push_back(static_cast<wchar_t>(0xDC00 + ((cp - 0x10000) & 0x3FF)));
    } else {
      out->push_back(static_cast<wchar_t>(cp));
    }
    i += extra + 1;
  }
  return true;
}
#endif

struct FileStatus {
  int error = 0;  // the errno when the path could not be examined (EILSEQ: not UTF-8), else 0
  bool regular = false, directory = false;
  std::uint64_t bytes = 0;
};

inline FileStatus file_status(const std::string& path) {
  FileStatus s;
#if defined(_WIN32)
  std::wstring wide;
  struct _stat64 info {};
  const bool utf8 = utf8_to_utf16(path, &wide);
  // The C runtime's stat fails on a directory named with a trailing separator (C:\dir\ or
  // C:/dir/): drop it, except from a root (\ or C:\ stay as they are).
  while (wide.size() > 1 && (wide.back() == L'\\' || wide.back() == L'/') && !(wide.size() == 3 && wide[1] == L':'))
    wide.pop_back();
  if (!utf8) {
    s.error = EILSEQ;
  } else if (::_wstat64(wide.c_str(), &info) != 0) {
    s.error = errno;
  } else {
    s.regular = (info.st_mode & _S_IFMT) == _S_IFREG;
    s.directory = (info.st_mode & _S_IFMT) == _S_IFDIR;
    s.bytes = info.st_size > 0 ? static_cast<std::uint64_t>(info.st_size) : 0;
  }
#else
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    s.error = errno;
  } else {
    s.regular = S_ISREG(info.st_mode);
    s.directory = S_ISDIR(info.st_mode);
    s.bytes = info.st_size > 0 ? static_cast<std::uint64_t>(info.st_size) : 0;
  }
#endif
  return s;
}

// std::fopen with a UTF-8 path; `mode` is ASCII ("rb", "wb"). nullptr with errno set on failure.
inline std::FILE* open_file(const std::string& path, const char* mode) {
#if defined(_WIN32)
  std::wstring wide, wide_mode;
  if (!utf8_to_utf16(path, &wide)) {
    errno = EILSEQ;
    return nullptr;
  }
  for (const char* m = mode; *m; ++m) wide_mode.push_back(static_cast<wchar_t>(*m));
  return ::_wfopen(wide.c_str(), wide_mode.c_str());
#else
  return std::fopen(path.c_str(), mode);
#endif
}

}  // namespace lmm::detail
