// One table per learner's hyperparameters: reading --agent-config, "did you mean" for unknown
// keys, range checks and the JSON stored with a run are all derived from it, so a new setting is
// one row. Torch-free: the registry validates a run's settings without loading the learners.
#pragma once

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "agents/precision.h"
#include "common/names.h"
#include "common/status.h"

namespace eh::agents {

/// One hyperparameter: its key, the member of the settings struct `H` it sets, its valid range
/// [lo, hi] (an end excluded when lo_open / hi_open; unused by a Precision row, whose values are
/// kPrecisionNames'), and one line of documentation.
template <class H>
struct Setting {
  const char* key;                                                          ///< JSON key
  std::variant<int H::*, int64_t H::*, double H::*, Precision H::*> field;  ///< where in H
  double lo;        ///< smallest valid value
  double hi;        ///< largest valid value
  bool lo_open;     ///< lo itself is invalid
  bool hi_open;     ///< hi itself is invalid
  const char* doc;  ///< what it is, one line
};

/// A learner's hyperparameters, one row each, in the order their docs table lists them.
template <class H>
using SettingsTable = std::vector<Setting<H>>;

/// A bound that is no bound: settings valid up to (or down to) any value.
inline constexpr double kUnbounded = 1e18;

/// "[lo, hi]", "(lo, hi)", ">= lo", "> lo" or "any": the valid range, for messages and docs.
template <class H>
std::string RangeText(const Setting<H>& s) {
  if (std::holds_alternative<Precision H::*>(s.field)) {
    return fmt::format("one of {}", fmt::join(kPrecisionNames.Names(), ", "));
  }
  const bool no_lo = s.lo <= -kUnbounded, no_hi = s.hi >= kUnbounded;
  if (no_lo && no_hi) return "any";
  if (no_hi) return fmt::format("{} {}", s.lo_open ? ">" : ">=", s.lo);
  if (no_lo) return fmt::format("{} {}", s.hi_open ? "<" : "<=", s.hi);
  return fmt::format("{}{}, {}{}", s.lo_open ? "(" : "[", s.lo, s.hi, s.hi_open ? ")" : "]");
}

/// Every setting of `h` as a JSON object (what a run used).
template <class H>
nlohmann::json SettingsToJson(const SettingsTable<H>& table, const H& h) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& s : table) {
    std::visit(
        [&](auto member) {
          if constexpr (std::is_same_v<decltype(member), Precision H::*>) {
            j[s.key] = kPrecisionNames.ToString(h.*member);
          } else {
            j[s.key] = h.*member;
          }
        },
        s.field);
  }
  return j;
}

/// Reads the keys of `config` into `h`: unknown keys (with the nearest known one), values that
/// are not numbers, fractions given for integer settings and values out of range are
/// kInvalidArgument, prefixed with `agent`. `h` is left unchanged on failure.
template <class H>
Status ApplySettings(const char* agent, const SettingsTable<H>& table, const nlohmann::json& config,
                     H* h) {
  if (!config.is_object()) {
    return Fail(ErrorCode::kInvalidArgument, fmt::format("{}: config is not an object", agent));
  }
  H out = *h;
  for (const auto& [key, value] : config.items()) {
    const Setting<H>* row = nullptr;
    for (const auto& s : table) {
      if (key == s.key) row = &s;
    }
    if (!row) {
      std::vector<std::string> names;
      for (const auto& s : table) names.emplace_back(s.key);
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("{}: {}", agent, UnknownNameMessage("setting", key, names)));
    }
    if (auto* choice = std::get_if<Precision H::*>(&row->field)) {
      // The one setting that takes a name rather than a number.
      if (!value.is_string()) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("{}: setting '{}' takes a name ({}), not {}", agent, key,
                                fmt::join(kPrecisionNames.Names(), ", "), value.dump()));
      }
      auto parsed = kPrecisionNames.Parse(value.template get<std::string>());
      if (!parsed) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("{}: setting '{}': {}", agent, key, parsed.error().message));
      }
      // Refused where it is asked for, for every learner family alike: a precision this host
      // would only emulate never reaches a learner.
      if (auto why = PrecisionUnsupportedBecause(*parsed); !why.empty()) {
        return Fail(ErrorCode::kInvalidArgument, fmt::format("{}: {}", agent, why));
      }
      out.** choice = *parsed;
      continue;
    }
    if (!value.is_number()) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("{}: setting '{}' is not a number", agent, key));
    }
    const double x = value.template get<double>();
    const bool integral = !std::holds_alternative<double H::*>(row->field);
    if (integral && (!std::isfinite(x) || x != std::floor(x))) {
      return Fail(
          ErrorCode::kInvalidArgument,
          fmt::format("{}: setting '{}' takes an integer, not {}", agent, key, value.dump()));
    }
    if (!(row->lo_open ? x > row->lo : x >= row->lo) ||
        !(row->hi_open ? x < row->hi : x <= row->hi)) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("{}: setting '{}' = {} is out of range {}", agent, key, value.dump(),
                              RangeText(*row)));
    }
    std::visit(
        [&](auto member) {
          using T = std::decay_t<decltype(out.*member)>;
          if constexpr (!std::is_same_v<T, Precision>) out.*member = static_cast<T>(x);
        },
        row->field);
  }
  *h = out;
  return {};
}

}  // namespace eh::agents
