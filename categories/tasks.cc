#include "categories/tasks.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "common/names.h"

namespace eh::categories {

Status ValidateRegisteredTask(const TaskInfo& t) {
  const auto slash = t.name.find('/');
  const bool plain = std::all_of(t.name.begin(), t.name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' ||
           c == '/';
  });
  if (t.name.size() > 96 || !plain || slash == std::string::npos || slash == 0 ||
      slash + 1 == t.name.size() || t.name.find('/', slash + 1) != std::string::npos) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task name '{}': expected SUITE/TASK (letters, digits, '-', '_', '.'; "
                            "at most 96 characters), e.g. ext/{}",
                            t.name, slash == std::string::npos ? t.name : "my-task"));
  }
  const std::string prefix = t.name.substr(0, slash);
  if (t.suite != prefix) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task '{}' is named for suite '{}' but registered in suite '{}'",
                            t.name, prefix, t.suite));
  }
  if (kBuiltinSuiteNames.Find(t.suite)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("suite '{}' is built in and takes no new tasks; name the task in "
                            "your own suite, e.g. ext/{}",
                            t.suite, t.name.substr(slash + 1)));
  }
  if (!(t.normalisation.reference != t.normalisation.random) ||
      !std::isfinite(t.normalisation.random) || !std::isfinite(t.normalisation.reference)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("task '{}': the normalisation needs finite random and reference "
                            "scores that differ (got {} and {})",
                            t.name, t.normalisation.random, t.normalisation.reference));
  }
  return {};
}

TaskTable TaskTable::OfBuiltins(std::vector<TaskInfo> builtins) {
  TaskTable t;
  t.tasks_ = std::move(builtins);
  return t;
}

Result<TaskTable> TaskTable::WithRegistered(std::vector<TaskInfo> registered) const {
  TaskTable table;
  table.tasks_ = tasks_;
  for (auto& r : registered) {
    EH_TRY(ValidateRegisteredTask(r));
    if (table.Find(r.name)) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("task '{}' is registered twice", r.name));
    }
    r.registered = true;
    table.tasks_.push_back(std::move(r));
  }
  return table;
}

Result<const TaskInfo*> TaskTable::Find(const std::string& name) const {
  for (const auto& t : tasks_) {
    if (t.name == name) return &t;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("task", name, Names()));
}

std::vector<std::string> TaskTable::Names() const {
  std::vector<std::string> names;
  for (const auto& t : tasks_) names.push_back(t.name);
  return names;
}

}  // namespace eh::categories
