#include "common/names.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdint>

#include "common/utf8.h"

namespace eh {

namespace {

// A name as a message shows it: escaped (Printable) and cut after 80 bytes, saying its length.
std::string Shown(std::string_view name) {
  constexpr size_t kShown = 80;
  std::string shown = Printable(name.substr(0, kShown));
  if (name.size() > kShown) shown += fmt::format("... ({} bytes)", name.size());
  return shown;
}

}  // namespace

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
  if (name.size() > kMaxSuggestedName) return std::nullopt;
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

std::string UnknownNameMessage(const std::string& kind, const std::string& raw_name,
                               const std::vector<std::string>& candidates) {
  const std::string name = Shown(raw_name);
  if (auto near = NearestName(raw_name, candidates)) {
    return fmt::format("unknown {} '{}' (did you mean '{}'?)", kind, name, *near);
  }
  if (candidates.empty()) return fmt::format("unknown {} '{}'; there are none", kind, name);
  std::string known;
  for (size_t i = 0; i < candidates.size() && i < 12; ++i) {
    known += (i ? ", " : "") + candidates[i];
  }
  if (candidates.size() > 12) known += ", ...";
  return fmt::format("unknown {} '{}'; known: {}", kind, name, known);
}

namespace {

// The rule of each kind, as the error message states it.
const char* RuleOf(NameKind kind) {
  switch (kind) {
    case NameKind::kIdentifier:
      return "1-64 characters of letters, digits, '-', '_' and '.'";
    case NameKind::kTask:
      return "1-64 characters of letters, digits, '-', '_', '.' and '/'";
    case NameKind::kLabel:
      return "1-64 bytes of text without control characters";
    case NameKind::kText:
      return "1-4096 bytes of text without control characters";
  }
  return "";
}

bool IdentifierChar(unsigned char c, NameKind kind) {
  return std::isalnum(c) || c == '-' || c == '_' || c == '.' ||
         (kind == NameKind::kTask && c == '/');
}

}  // namespace

Status CheckName(std::string_view what, std::string_view name, NameKind kind) {
  bool ok = !name.empty() && name.size() <= (kind == NameKind::kText ? 4096u : 64u);
  if (ok && (kind == NameKind::kLabel || kind == NameKind::kText)) {
    ok = Printable(name) == name;
  } else if (ok) {
    ok = std::all_of(name.begin(), name.end(), [kind](char c) {
      return IdentifierChar(static_cast<unsigned char>(c), kind);
    });
  }
  if (ok) return {};
  return Fail(ErrorCode::kInvalidArgument, fmt::format("{} '{}' is not valid: {} are {}", what,
                                                       Shown(name), what, RuleOf(kind)));
}

std::string Printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      out += fmt::format("\\x{:02x}", c);
      ++i;
      continue;
    }
    if (c < 0x80) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    // One UTF-8 sequence: its length from the lead byte, then validity from the checker.
    const size_t len = c >= 0xf0 ? 4 : c >= 0xe0 ? 3 : c >= 0xc0 ? 2 : 1;
    const std::string_view seq = text.substr(i, len);
    if (seq.size() != len || len == 1 || FirstInvalidUtf8(seq)) {
      out += fmt::format("\\x{:02x}", c);
      ++i;
      continue;
    }
    uint32_t cp = c & (0xff >> (len + 1));
    for (size_t k = 1; k < len; ++k) cp = (cp << 6) | (static_cast<unsigned char>(seq[k]) & 0x3f);
    const bool c1 = cp >= 0x80 && cp <= 0x9f;
    const bool bidi = (cp >= 0x202a && cp <= 0x202e) || (cp >= 0x2066 && cp <= 0x2069);
    if (c1 || bidi) {
      out += fmt::format("\\u{:04x}", cp);
    } else {
      out += seq;
    }
    i += len;
  }
  return out;
}

}  // namespace eh
