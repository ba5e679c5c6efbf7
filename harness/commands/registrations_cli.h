// The `list` and `remove` halves that `agents` and `tasks` share: both keep a registrations file,
// list it as a table or JSON, and remove an entry by name (with the nearest names when it is not
// there). Each command adds its own `register`.
#pragma once

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <string>
#include <vector>

#include "common/names.h"
#include "common/status.h"
#include "harness/commands/commands.h"
#include "harness/table.h"

namespace eh::harness {

/// The list and remove subcommands of a registrations command, and what they parsed.
class RegistrationsCli {
 public:
  /// Adds `list` (`list_help`, --format table|json) and `remove NAME` (`what`, e.g. "agent")
  /// under `parent`; `reg` and both take the global options after them too.
  void Add(CLI::App* parent, CLI::App* reg, const std::string& list_help, const std::string& what) {
    list_ = parent->add_subcommand("list", list_help);
    AddEnumOption(list_, "--format", &format_, kOutputFormatNames,
                  OutputFormatNames({OutputFormat::kTable, OutputFormat::kJson}), "table | json");
    remove_ = parent->add_subcommand("remove", "Remove a registration");
    remove_->add_option("name", remove_name_, "Registered " + what + " name")->required();
    for (auto* s : {reg, list_, remove_}) s->fallthrough();
  }

  /// Whether `remove` was the subcommand given.
  bool removing() const { return remove_ != nullptr && remove_->parsed(); }

  /// The name `remove` was given.
  const std::string& remove_name() const { return remove_name_; }

  /// Erases the entry whose `name_of` is remove_name() from `entries`; kInvalidArgument with the
  /// registered names' suggestion (`what`, e.g. "registered agent") when there is none.
  template <class T, class NameOf>
  Status Erase(std::vector<T>* entries, const std::string& what, NameOf name_of) const {
    const auto it = std::find_if(entries->begin(), entries->end(),
                                 [&](const T& e) { return name_of(e) == remove_name_; });
    if (it == entries->end()) {
      std::vector<std::string> names;
      for (const auto& e : *entries) names.push_back(name_of(e));
      return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage(what, remove_name_, names));
    }
    entries->erase(it);
    return {};
  }

  /// Prints `t` as `list --format` asked.
  void Print(const TextTable& t) const {
    if (format_ == OutputFormat::kJson) {
      fmt::print("{}\n", ToJsonRows(t).dump(2));
    } else {
      fmt::print("{}", FormatAligned(t));
    }
  }

 private:
  CLI::App* list_ = nullptr;
  CLI::App* remove_ = nullptr;
  OutputFormat format_ = OutputFormat::kTable;
  std::string remove_name_;
};

}  // namespace eh::harness
