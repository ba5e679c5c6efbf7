// "Did you mean ...?" for every place a user types a name (task, agent, category, flag value).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace eh {

/// Levenshtein distance between two strings, case-insensitive.
int EditDistance(const std::string& a, const std::string& b);

/// The candidate closest to `name` if it is plausibly a typo of it (distance ≤ max(2, |name|/3)),
/// or a candidate that contains `name` as a suffix after a '/' (so "cartpole-swingup" finds
/// "dmc/cartpole-swingup").
std::optional<std::string> NearestName(const std::string& name,
                                       const std::vector<std::string>& candidates);

/// "unknown <kind> 'x' (did you mean 'y'?)" or "unknown <kind> 'x'; known: a, b, c".
std::string UnknownNameMessage(const std::string& kind, const std::string& name,
                               const std::vector<std::string>& candidates);

}  // namespace eh
