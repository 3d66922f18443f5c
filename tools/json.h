// A tiny JSON writer for the tool's --json output (objects, arrays, strings, numbers).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace lmm::tools {

class Json {
 public:
  Json& begin_object(const char* key = nullptr) { return open(key, '{'); }
  Json& end_object() { return close('}'); }
  Json& begin_array(const char* key = nullptr) { return open(key, '['); }
  Json& end_array() { return close(']'); }

  Json& value(const char* key, const std::string& v) {
    prefix(key);
    quote(v);
    return *this;
  }
  Json& value(const char* key, const char* v) { return value(key, std::string(v)); }
  Json& value(const char* key, bool v) {
    prefix(key);
    out_ += v ? "true" : "false";
    return *this;
  }
  Json& value(const char* key, double v) {
    prefix(key);
    if (!std::isfinite(v)) {
      out_ += "null";
    } else {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.9g", v);
      out_ += buf;
    }
    return *this;
  }
  Json& value(const char* key, int v) { return integer(key, static_cast<long long>(v)); }
  Json& value(const char* key, unsigned v) { return integer(key, static_cast<long long>(v)); }
  Json& value(const char* key, long v) { return integer(key, static_cast<long long>(v)); }
  Json& value(const char* key, unsigned long v) { return integer(key, static_cast<long long>(v)); }
  Json& value(const char* key, long long v) { return integer(key, v); }
  Json& value(const char* key, unsigned long long v) { return integer(key, static_cast<long long>(v)); }

  const std::string& str() const { return out_; }

 private:
  Json& integer(const char* key, long long v) {
    prefix(key);
    out_ += std::to_string(v);
    return *this;
  }
  Json& open(const char* key, char c) {
    prefix(key);
    out_ += c;
    first_.push_back(true);
    return *this;
  }
  Json& close(char c) {
    first_.pop_back();
    out_ += c;
    return *this;
  }
  void prefix(const char* key) {
    if (!first_.empty()) {
      if (!first_.back()) out_ += ", ";
      first_.back() = false;
    }
    if (key) {
      quote(key);
      out_ += ": ";
    }
  }
  // The length of the valid UTF-8 sequence at s[i], 0 if it is not one (a stray continuation
  // byte, a truncated or overlong sequence, a surrogate, beyond U+10FFFF).
  static std::size_t utf8_length(const std::string& s, std::size_t i) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char c = b(i);
    const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    if (n <= 1 || i + n > s.size()) return n == 1 ? 1 : 0;
    std::uint32_t cp = c & (0x7F >> n);
    for (std::size_t k = 1; k < n; ++k) {
      if ((b(i + k) & 0xC0) != 0x80) return 0;
      cp = (cp << 6) | (b(i + k) & 0x3F);
    }
    const std::uint32_t least[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < least[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
    return n;
  }
  // A JSON string of `s`; bytes that are not UTF-8 (a name from a damaged file) become U+FFFD.
  void quote(const std::string& s) {
    out_ += '"';
    for (std::size_t i = 0; i < s.size();) {
      const std::size_t n = utf8_length(s, i);
      if (n == 0) {
        out_ += "\\ufffd";
        ++i;
        continue;
      }
      if (n > 1) {
        out_.append(s, i, n);
        i += n;
        continue;
      }
      const char c = s[i++];
      switch (c) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out_ += buf;
          } else {
            out_ += c;
          }
      }
    }
    out_ += '"';
  }

  std::string out_;
  std::vector<bool> first_;
};

}  // namespace lmm::tools
