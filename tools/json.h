// A tiny JSON writer for the tool's --json output (objects, arrays, strings, numbers).
#pragma once

#include <cmath>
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
  void quote(const std::string& s) {
    out_ += '"';
    for (char c : s) {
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
