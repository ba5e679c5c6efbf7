// "Did you mean ...?" for every place a user types a name (task, agent, category, flag value).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace eh {

/// What a name may be made of, by what it names. One rule per kind, checked wherever a name
/// enters (a command line, a registry file, an import, a categories file).
enum class NameKind {
  kIdentifier,  ///< agents, categories, import sources: 1-64 letters, digits, '-', '_', '.'
  kTask,        ///< tasks: the same, plus '/' between suite and name
  kLabel,       ///< families, imported agents: 1-64 bytes of UTF-8 text, no control characters
  kText,        ///< import sources (a file path by default): the same, up to 4096 bytes
};

/// Checks `name` against `kind`'s rule; kInvalidArgument says the rule and shows the name
/// through Printable. `what` names it in the message ("agent name", "category id").
Status CheckName(std::string_view what, std::string_view name, NameKind kind);

/// `text` safe to print on a terminal or in a table: control characters (C0, DEL, C1), the
/// bidirectional overrides and isolates (U+202A-U+202E, U+2066-U+2069) and invalid UTF-8 bytes
/// are shown as escapes (\x1b, \u202e), so stored text cannot move the cursor, retitle the
/// window or reverse what follows. Plain text comes back unchanged.
std::string Printable(std::string_view text);

/// Levenshtein distance between two strings, case-insensitive.
int EditDistance(const std::string& a, const std::string& b);

/// The candidate closest to `name` if it is plausibly a typo of it (distance ≤ max(2, |name|/3)),
/// or a candidate that contains `name` as a suffix after a '/' (so "cartpole-swingup" finds
/// "dmc/cartpole-swingup"). Names longer than kMaxSuggestedName get no suggestion: no name is
/// that long, and the distance costs |name| × |candidate|.
std::optional<std::string> NearestName(const std::string& name,
                                       const std::vector<std::string>& candidates);

/// The longest name NearestName looks for a suggestion for.
inline constexpr size_t kMaxSuggestedName = 256;

/// "unknown <kind> 'x' (did you mean 'y'?)" or "unknown <kind> 'x'; known: a, b, c"; 'x' is
/// shown through Printable and cut after 80 bytes.
std::string UnknownNameMessage(const std::string& kind, const std::string& name,
                               const std::vector<std::string>& candidates);

}  // namespace eh
