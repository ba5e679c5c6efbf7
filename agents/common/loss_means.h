// Running means of a learner's training losses between two reports (agents::TrainingStats).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

namespace eh::agents {

/// Sums each named loss over updates and hands out their means, starting over at each Take.
class LossMeans {
 public:
  /// Counts one update whose losses Add will report.
  void BeginUpdate() { ++updates_; }

  /// Adds one update's value of loss `name`.
  void Add(const std::string& name, double value) {
    auto& s = sums_[name];
    s.first += value;
    ++s.second;
  }

  /// One update's terms at once: BeginUpdate, then Add for each term that is not 0 (a 0 is a
  /// term the learner has not, or did not compute in this update, and is left out).
  void AddUpdate(std::initializer_list<std::pair<const char*, double>> terms) {
    BeginUpdate();
    for (const auto& [name, value] : terms) {
      if (value != 0) Add(name, value);
    }
  }

  /// {"updates": n, name: mean, ...} since the last call, then starts over; {} without updates.
  nlohmann::json Take() {
    nlohmann::json out = nlohmann::json::object();
    if (updates_ > 0) {
      out["updates"] = updates_;
      for (const auto& [name, s] : sums_) out[name] = s.first / static_cast<double>(s.second);
    }
    sums_.clear();
    updates_ = 0;
    return out;
  }

 private:
  std::map<std::string, std::pair<double, int64_t>> sums_;
  int64_t updates_ = 0;
};

}  // namespace eh::agents
