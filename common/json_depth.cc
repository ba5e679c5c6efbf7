#include "common/json_depth.h"

#include <fmt/format.h>

#include <string>

#include "common/utf8.h"

namespace eh {

std::optional<size_t> JsonTooDeepAt(std::string_view text, int max_depth) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character, whatever it is, cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::nullopt;
}

Result<nlohmann::json> ParseJsonText(std::string_view text) {
  if (auto deep = JsonTooDeepAt(text)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: nested more than {} levels deep", DescribeOffset(text, *deep),
                            kMaxJsonDepth));
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // "[json.exception.parse_error.101] parse error at line 3, column 14: syntax error while
    // parsing object - unexpected '}'; expected string literal": the part after the position.
    std::string why = e.what();
    const auto at = why.find(" at line ");
    if (at != std::string::npos) why = why.substr(at + 4);
    const auto syntax = why.find(": syntax error while parsing ");
    if (syntax != std::string::npos) {
      const auto dash = why.find(" - ", syntax);
      if (dash != std::string::npos) why = why.substr(0, syntax) + ": " + why.substr(dash + 3);
    }
    return Fail(ErrorCode::kInvalidArgument, "not valid JSON: " + why);
  } catch (const nlohmann::json::exception& e) {
    // The parser's other refusals carry no position: a number too large for a double
    // ("[json.exception.out_of_range.406] number overflow parsing '1e444445'").
    std::string why = e.what();
    const auto id_end = why.find("] ");
    if (why.rfind("[json.exception.", 0) == 0 && id_end != std::string::npos) {
      why = why.substr(id_end + 2);
    }
    return Fail(ErrorCode::kInvalidArgument, "not valid JSON: " + why);
  }
}

}  // namespace eh
