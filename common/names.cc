#include "common/names.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>

namespace eh {

int EditDistance(const std::string& a, const std::string& b) {
  std::vector<int> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (same ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::optional<std::string> NearestName(const std::string& name,
                                       const std::vector<std::string>& candidates) {
  for (const auto& c : candidates) {
    const auto slash = c.find('/');
    if (slash != std::string::npos && EditDistance(c.substr(slash + 1), name) == 0) return c;
  }
  std::optional<std::string> best;
  int best_d = 0;
  for (const auto& c : candidates) {
    const auto slash = c.find('/');
    int d = EditDistance(name, c);
    if (slash != std::string::npos) d = std::min(d, EditDistance(name, c.substr(slash + 1)));
    if (!best || d < best_d) {
      best = c;
      best_d = d;
    }
  }
  const int limit = std::max<int>(2, static_cast<int>(name.size()) / 3);
  if (best && best_d <= limit) return best;
  return std::nullopt;
}

std::string UnknownNameMessage(const std::string& kind, const std::string& name,
                               const std::vector<std::string>& candidates) {
  if (auto near = NearestName(name, candidates)) {
    return fmt::format("unknown {} '{}' (did you mean '{}'?)", kind, name, *near);
  }
  std::string known;
  for (size_t i = 0; i < candidates.size() && i < 12; ++i) {
    known += (i ? ", " : "") + candidates[i];
  }
  if (candidates.size() > 12) known += ", ...";
  return fmt::format("unknown {} '{}'; known: {}", kind, name, known);
}

}  // namespace eh
