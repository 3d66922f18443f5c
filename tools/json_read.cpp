#include "json_read.h"

#include <cstdlib>
#include <cstring>

namespace lmm::tools {

const JsonValue* JsonValue::find(const std::string& key) const {
  for (const auto& [k, v] : object)
    if (k == key) return &v;
  return nullptr;
}

namespace {

constexpr int kMaxDepth = 64;  // deeper nesting is refused rather than recursed into

class Parser {
 public:
  explicit Parser(const std::string& text) : s_(text) {}

  bool parse(JsonValue* out, std::string* error) {
    skip();
    if (!value(out, 0)) return fail(error);
    skip();
    if (i_ != s_.size()) {
      what_ = "unexpected text after the value";
      return fail(error);
    }
    return true;
  }

 private:
  bool fail(std::string* error) const {
    std::size_t line = 1, column = 1;
    for (std::size_t k = 0; k < i_ && k < s_.size(); ++k) {
      if (s_[k] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    *error = "line " + std::to_string(line) + ", column " + std::to_string(column) + ": " + what_;
    return false;
  }
  bool error(const char* what) {
    what_ = what;
    return false;
  }
  void skip() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    if (s_.compare(i_, n, word) != 0) return error("expected a value");
    i_ += n;
    return true;
  }
  bool value(JsonValue* v, int depth) {
    if (depth > kMaxDepth) return error("nested too deeply");
    if (i_ >= s_.size()) return error("unexpected end of the text");
    const char c = s_[i_];
    if (c == '{') return object(v, depth);
    if (c == '[') return array(v, depth);
    if (c == '"') {
      v->kind = JsonValue::Kind::String;
      return string(&v->string);
    }
    if (c == 't' || c == 'f') {
      v->kind = JsonValue::Kind::Bool;
      v->boolean = c == 't';
      return literal(c == 't' ? "true" : "false");
    }
    if (c == 'n') {
      v->kind = JsonValue::Kind::Null;
      return literal("null");
    }
    return number(v);
  }
  bool number(JsonValue* v) {
    const std::size_t start = i_;
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    auto digits = [&] {
      const std::size_t d = i_;
      while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') ++i_;
      return i_ > d;
    };
    if (!digits()) return error("expected a value");
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (!digits()) return error("expected digits after '.'");
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      if (!digits()) return error("expected an exponent");
    }
    v->kind = JsonValue::Kind::Number;
    v->number = std::strtod(s_.substr(start, i_ - start).c_str(), nullptr);
    return true;
  }
  bool string(std::string* out) {
    ++i_;  // the opening quote
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (static_cast<unsigned char>(c) < 0x20) return error("a control character inside a string");
      if (c == '\\') {
        if (i_ >= s_.size()) break;
        const char e = s_[i_++];
        switch (e) {
          case '"': c = '"'; break;
          case '\\': c = '\\'; break;
          case '/': c = '/'; break;
          case 'b': c = '\b'; break;
          case 'f': c = '\f'; break;
          case 'n': c = '\n'; break;
          case 'r': c = '\r'; break;
          case 't': c = '\t'; break;
          case 'u': {
            if (i_ + 4 > s_.size()) return error("a short \\u escape");
            const long code = std::strtol(s_.substr(i_, 4).c_str(), nullptr, 16);
            i_ += 4;
            if (code >= 0x80) return error("\\u escapes beyond ASCII are not supported");
            c = static_cast<char>(code);
            break;
          }
          default: return error("an unknown escape in a string");
        }
      }
      out->push_back(c);
    }
    if (i_ >= s_.size()) return error("a string without its closing quote");
    ++i_;
    return true;
  }
  bool array(JsonValue* v, int depth) {
    v->kind = JsonValue::Kind::Array;
    ++i_;
    skip();
    if (i_ < s_.size() && s_[i_] == ']') {
      ++i_;
      return true;
    }
    for (;;) {
      v->array.emplace_back();
      skip();
      if (!value(&v->array.back(), depth + 1)) return false;
      skip();
      if (i_ < s_.size() && s_[i_] == ',') {
        ++i_;
        continue;
      }
      if (i_ < s_.size() && s_[i_] == ']') {
        ++i_;
        return true;
      }
      return error("expected ',' or ']'");
    }
  }
  bool object(JsonValue* v, int depth) {
    v->kind = JsonValue::Kind::Object;
    ++i_;
    skip();
    if (i_ < s_.size() && s_[i_] == '}') {
      ++i_;
      return true;
    }
    for (;;) {
      skip();
      if (i_ >= s_.size() || s_[i_] != '"') return error("expected a member name in quotes");
      std::string key;
      if (!string(&key)) return false;
      skip();
      if (i_ >= s_.size() || s_[i_] != ':') return error("expected ':'");
      ++i_;
      skip();
      v->object.emplace_back(std::move(key), JsonValue{});
      if (!value(&v->object.back().second, depth + 1)) return false;
      skip();
      if (i_ < s_.size() && s_[i_] == ',') {
        ++i_;
        continue;
      }
      if (i_ < s_.size() && s_[i_] == '}') {
        ++i_;
        return true;
      }
      return error("expected ',' or '}'");
    }
  }

  const std::string& s_;
  std::size_t i_ = 0;
  const char* what_ = "";
};

}  // namespace

bool parse_json(const std::string& text, JsonValue* out, std::string* error) {
  *out = JsonValue{};
  return Parser(text).parse(out, error);
}

}  // namespace lmm::tools
