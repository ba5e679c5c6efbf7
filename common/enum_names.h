// One table of {value, name} pairs per enum, from which its text form, its parser (with the "did
// you mean" suggestion) and its list of valid names all derive, so the directions cannot drift.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/names.h"
#include "common/status.h"

namespace eh {

namespace enum_names_detail {
// Not constexpr on purpose: reaching it while a constexpr table is built makes the table's
// definition fail to compile, which is how a duplicated value or name, or an empty name, shows.
inline void InvalidEnumNamesTable() {}
}  // namespace enum_names_detail

/// The stable names of an enum's values; build one with MakeEnumNames.
template <class E, size_t N>
class EnumNames {
 public:
  /// One value and its name.
  using Entry = std::pair<E, std::string_view>;

  /// Takes the table's parts; MakeEnumNames is the way to call it. Define the result constexpr:
  /// the checks below then run at compile time.
  constexpr EnumNames(const char* kind, const std::pair<E, const char*> (&entries)[N],
                      const char* unnamed)
      : entries_(Copy(entries, std::make_index_sequence<N>())), kind_(kind), unnamed_(unnamed) {
    for (size_t i = 0; i < N; ++i) {
      if (entries_[i].second.empty()) enum_names_detail::InvalidEnumNamesTable();
      for (size_t j = 0; j < i; ++j) {
        if (entries_[i].first == entries_[j].first || entries_[i].second == entries_[j].second) {
          enum_names_detail::InvalidEnumNamesTable();
        }
      }
    }
  }

  /// The name of `v`, or the table's fallback for a value it does not list (an enum cast from a
  /// stray integer); NUL-terminated, because every name was given as a C string.
  constexpr const char* ToString(E v) const {
    for (const Entry& entry : entries_) {
      if (entry.first == v) return entry.second.data();
    }
    return unnamed_;
  }

  /// The value named exactly `name`, or nullopt.
  constexpr std::optional<E> Find(std::string_view name) const {
    for (const Entry& entry : entries_) {
      if (entry.second == name) return entry.first;
    }
    return std::nullopt;
  }

  /// The value named `name`, or kInvalidArgument "unknown <kind> 'x' (did you mean 'y'?)".
  Result<E> Parse(std::string_view name) const {
    if (auto e = Find(name)) return *e;
    return Fail(ErrorCode::kInvalidArgument,
                UnknownNameMessage(std::string(kind_), std::string(name), Names()));
  }

  /// Every name, in table order (for CLI choices, help texts and suggestions).
  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    names.reserve(N);
    for (const auto& entry : entries_) names.emplace_back(entry.second);
    return names;
  }

  /// Every {value, name} pair, in table order.
  constexpr const std::array<Entry, N>& entries() const { return entries_; }

  /// What one value is called in error messages ("interval method").
  constexpr std::string_view kind() const { return kind_; }

 private:
  // C++17's std::pair has no constexpr assignment, so the array is built in one expression.
  template <size_t... I>
  static constexpr std::array<Entry, N> Copy(const std::pair<E, const char*> (&entries)[N],
                                             std::index_sequence<I...>) {
    return {{Entry(entries[I].first, entries[I].second)...}};
  }

  std::array<Entry, N> entries_;
  const char* kind_;
  const char* unnamed_;
};

/// Builds an enum's names table, its size taken from the list: `constexpr auto kModeNames =
/// MakeEnumNames<Mode>("mode", {{Mode::kEval, "eval"}, ...})`. `kind` names a value in
/// unknown-name messages; `unnamed` is what ToString gives a value missing from the table. In a
/// constexpr definition a repeated value or name, or an empty name, fails to compile.
template <class E, size_t N>
constexpr EnumNames<E, N> MakeEnumNames(const char* kind,
                                        const std::pair<E, const char*> (&entries)[N],
                                        const char* unnamed = "?") {
  return EnumNames<E, N>(kind, entries, unnamed);
}

}  // namespace eh
