// evalharness: a thin dispatcher over the libraries. All logic lives in the commands.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "agents/external/registrations.h"
#include "common/allocator.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"

namespace eh::harness {

std::string DefaultDbPath() {
  const char* env = std::getenv("EVALHARNESS_DB");
  return env && *env ? env : "evalharness.db";
}

}  // namespace eh::harness

int main(int argc, char** argv) {
  using namespace eh::harness;
  // Before any command runs: training updates churn multi-MiB tensors (common/allocator.h).
  const eh::EnvLookup env = eh::ProcessEnv();
  eh::TuneAllocator(env);
  if (!eh::MallocChoiceIsValid(env)) {
    std::fprintf(stderr, "evalharness: warning: %s=%s is not 'tuned' or 'glibc'; using 'tuned'\n",
                 eh::kMallocChoiceVariable, std::getenv(eh::kMallocChoiceVariable));
  }
  CLI::App app{"evalharness: per-category evaluation of representation learning for pixel RL"};
  app.require_subcommand(1);
  app.set_version_flag("--version", EVALHARNESS_VERSION);
  CommonOptions common;
  common.db_path = DefaultDbPath();
  app.add_option("--db", common.db_path,
                 "Results database (default $EVALHARNESS_DB or ./evalharness.db)")
      ->envname("EVALHARNESS_DB")
      ->check(
          [](const std::string& path) -> std::string {
            // SQLite reads "file:..." as a URI (mode=memory, another vfs): a results
            // database is a file the harness owns, named by its path.
            return path.rfind("file:", 0) == 0 ? "--db takes a file path, not an SQLite URI ('" +
                                                     path + "'); name the file itself"
                                               : "";
          },
          "PATH");
  app.add_option("--categories-file", common.categories_file,
                 "JSON file with user-defined categories, added to C1..C8");
  common.agents_file = eh::agents::DefaultRegistrationsPath();
  app.add_option("--agents-file", common.agents_file,
                 "Registered external agents (default $EVALHARNESS_AGENTS or "
                 "~/.config/evalharness/agents.json)");
  common.tasks_file = eh::suites::DefaultTaskRegistrationsPath();
  app.add_option("--tasks-file", common.tasks_file,
                 "Registered external tasks (default $EVALHARNESS_TASKS or "
                 "~/.config/evalharness/tasks.json)");
  std::vector<std::unique_ptr<Command>> commands;
  commands.push_back(MakeListCommand(app, common));
  commands.push_back(MakeValidateCommand(app, common));
  commands.push_back(MakeRunCommand(app, common));
  commands.push_back(MakeRunCellCommand(app, common));
  commands.push_back(MakeReportCommand(app, common));
  commands.push_back(MakeQueryCommand(app, common));
  commands.push_back(MakeRenderCommand(app, common));
  commands.push_back(MakeModelCommand(app, common));
  commands.push_back(MakeTagsCommand(app, common));
  commands.push_back(MakeImportCommand(app, common));
  commands.push_back(MakeAgentsCommand(app, common));
  commands.push_back(MakeTasksCommand(app, common));
  commands.push_back(MakeMergeCommand(app, common));
  commands.push_back(MakeStatusCommand(app, common));
  // Global options are accepted after the subcommand too ("run --db x ...").
  for (auto& c : commands) c->app()->fallthrough();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  // An exception that escapes a command is a bug: said as such, with its message, and exit 70
  // instead of std::terminate's abort (134), which a scheduler would read as a crash.
  for (auto& c : commands) {
    if (c->app()->parsed()) return RunGuarded([&] { return c->Execute(); });
  }
  return kExitUsage;
}
