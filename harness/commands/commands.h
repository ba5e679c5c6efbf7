// One function per CLI subcommand: each adds its options to the app and returns the action
// to run after parsing (parse, then execute).
#pragma once

#include <CLI/CLI.hpp>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "categories/category.h"
#include "common/enum_names.h"
#include "results_db/database.h"
#include "suites/external/task_registrations.h"

namespace eh::harness {

/// Options several subcommands share.
struct CommonOptions {
  std::string db_path;          ///< --db, default $EVALHARNESS_DB or ./evalharness.db
  std::string categories_file;  ///< --categories-file
  std::string agents_file;      ///< --agents-file, default $EVALHARNESS_AGENTS or ~/.config/...
  std::string tasks_file;       ///< --tasks-file, default $EVALHARNESS_TASKS or ~/.config/...
};

/// What a command plans, matches and reports with: the built-in and registered tasks
/// (--tasks-file) and the cells (--categories-file, which may name registered tasks).
struct TaskContext {
  suites::TaskCatalogue tasks;    ///< built-in plus registered tasks, and how each runs
  categories::CategorySet cells;  ///< C1–C8 plus the categories file's cells
};

/// Loads the registered tasks, then the cells over them: the built-ins, the categories file's,
/// and those stored in the database (--db, if it exists) that neither defines, so a user cell's
/// runs are reported under it without its file. A stored cell that no longer parses (a task it
/// names was removed) is left out with a warning on stderr.
Result<TaskContext> LoadTaskContext(const CommonOptions& common);

/// Stores every cell of `cells` in `db` (db::Database::StoreCells), as `run` and `import` do
/// before writing runs under them.
Status RememberCells(db::Database& db, const categories::CategorySet& cells);

/// A subcommand: its constructor adds its options to the app, Execute runs it after parsing.
class Command {
 public:
  virtual ~Command() = default;

  /// Runs the parsed command and returns the process exit code.
  virtual int Execute() = 0;

  /// The CLI11 subcommand, to ask whether it was the one given.
  CLI::App* app() const { return app_; }

 protected:
  CLI::App* app_ = nullptr;
};

/// Adds option `name` whose value must be one of `allowed` (names in `table`) and stores it
/// parsed in `*value`. CLI11 checks the choice before the callback runs, so a bad value gets
/// the same message as a plain string option with that check.
template <class E, size_t N>
CLI::Option* AddEnumOption(CLI::App* app, const std::string& name, E* value,
                           const EnumNames<E, N>& table, std::vector<std::string> allowed,
                           const std::string& help) {
  return app
      ->add_option_function<std::string>(
          name,
          [value, &table](const std::string& text) {
            if (auto parsed = table.Find(text)) *value = *parsed;
          },
          help)
      ->check(CLI::IsMember(std::move(allowed)));
}

/// The default database path: $EVALHARNESS_DB if set, else ./evalharness.db.
std::string DefaultDbPath();

/// `list tasks|categories|agents [--where k=v] [--format table|json|csv]`.
std::unique_ptr<Command> MakeListCommand(CLI::App& app, const CommonOptions& common);
/// `validate [--category C]`.
std::unique_ptr<Command> MakeValidateCommand(CLI::App& app, const CommonOptions& common);
/// `run --category C ...`.
std::unique_ptr<Command> MakeRunCommand(CLI::App& app, const CommonOptions& common);
/// `run-cell --run-id N | --plan FILE --index I`: executes one run (not a category × suite cell).
std::unique_ptr<Command> MakeRunCellCommand(CLI::App& app, const CommonOptions& common);
/// `report [--category C] [--format md|json|csv]`.
std::unique_ptr<Command> MakeReportCommand(CLI::App& app, const CommonOptions& common);
/// `render --task T --out sheet.png`: a contact sheet of pixel observations.
std::unique_ptr<Command> MakeRenderCommand(CLI::App& app, const CommonOptions& common);

/// `model`: a control-suite task's compiled MuJoCo model as MJCF or as JSON facts.
std::unique_ptr<Command> MakeModelCommand(CLI::App& app, const CommonOptions& common);
/// `tags [--measure] [--task T] [--episodes N]`: declared vs measured task tags.
std::unique_ptr<Command> MakeTagsCommand(CLI::App& app, const CommonOptions& common);
/// `agents register|list|remove`: stored registrations of external agents.
std::unique_ptr<Command> MakeAgentsCommand(CLI::App& app, const CommonOptions& common);
/// `tasks register|list|remove`: stored registrations of external environments as tasks.
std::unique_ptr<Command> MakeTasksCommand(CLI::App& app, const CommonOptions& common);
/// `query "SQL"` on a read-only connection.
std::unique_ptr<Command> MakeQueryCommand(CLI::App& app, const CommonOptions& common);
/// `import FILE [--source TEXT]`: published or external results stored as imported runs.
std::unique_ptr<Command> MakeImportCommand(CLI::App& app, const CommonOptions& common);
/// `merge SHARD... --into DB`: shard databases folded into one, idempotently.
std::unique_ptr<Command> MakeMergeCommand(CLI::App& app, const CommonOptions& common);
/// `status [--shard-dir DIR] [--slurm JOBID]`: runs done / running / failed / pending.
std::unique_ptr<Command> MakeStatusCommand(CLI::App& app, const CommonOptions& common);

}  // namespace eh::harness
