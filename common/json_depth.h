// JSON text from files users write: a bound on its nesting, and one parse that says where the
// text stops being JSON.
//
// nlohmann::json parses deep nesting without trouble, but copying, comparing or destroying such
// a value recurses once per level: a categories file nested 100 000 levels deep overflowed the
// stack. Files the harness reads are never deeper than a few levels, so their text is checked
// before it is parsed.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

#include "common/status.h"

namespace eh {

/// The deepest nesting any file the harness reads needs, with room to spare.
inline constexpr int kMaxJsonDepth = 64;

/// The byte offset of the first '[' or '{' that opens level `max_depth` + 1 of `text` (outside
/// strings), or nullopt when `text` nests no deeper than `max_depth`. Linear, no allocation.
std::optional<size_t> JsonTooDeepAt(std::string_view text, int max_depth = kMaxJsonDepth);

/// `text` parsed, or kInvalidArgument saying where it stops being JSON: "not valid JSON: line 3,
/// column 14: unexpected '}'; expected string literal" (the parser's words), or the line and
/// column of the bracket that opens a level deeper than kMaxJsonDepth.
Result<nlohmann::json> ParseJsonText(std::string_view text);

}  // namespace eh
