// A small JSON reader for the tool's inputs (lmm play's scripts): the whole grammar of RFC 8259
// except \u escapes beyond ASCII; errors name the line and column.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace lmm::tools {

struct JsonValue {
  enum class Kind { Null, Bool, Number, String, Array, Object } kind = Kind::Null;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<JsonValue> array;
  std::vector<std::pair<std::string, JsonValue>> object;  // in file order
  // The member named `key`, or nullptr.
  const JsonValue* find(const std::string& key) const;
};

// Parses `text`; false with `error` ("line L, column C: what") when it is not JSON.
bool parse_json(const std::string& text, JsonValue* out, std::string* error);

}  // namespace lmm::tools
