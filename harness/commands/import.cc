// `evalharness import FILE [--source TEXT] [--format auto|csv|json]`: published or external
// per-run results stored as imported runs, all rows or none.
#include "reports/import.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <map>

#include "categories/category.h"
#include "categories/tasks.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "results_db/database.h"

namespace eh::harness {
namespace {

class ImportCommand final : public Command {
 public:
  ImportCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand(
        "import", "Store published/external results (CSV or JSON rows) as imported runs");
    app_->add_option("file", file_,
                     fmt::format("CSV or JSON file with rows of {} (agent, task, seed and score "
                                 "required; rows with a step are the points of a learning curve)",
                                 fmt::join(reports::ImportColumns(), ", ")))
        ->required();
    app_->add_option("--source", source_,
                     "Where the numbers come from (paper, table); shown in reports (default: "
                     "the file name)");
    app_->add_option("--format", format_, "auto | csv | json")
        ->check(CLI::IsMember({"auto", "csv", "json"}));
  }

  int Execute() override {
    auto context = LoadTaskContext(common_);
    if (!context) return ReportError(context.error());
    const categories::TaskTable& tasks = context->tasks.table();
    const categories::CategorySet* cells = &context->cells;
    auto db = db::Database::Open(common_.db_path);
    if (!db) return ReportError(db.error());
    if (auto st = RememberCells(*db, *cells); !st) return ReportError(st.error());
    const std::string source = source_.empty() ? file_ : source_;
    auto summary = reports::ImportFile(*db, file_, source, format_, tasks);
    if (!summary) return ReportError(summary.error());
    // Say which cells the rows landed in, so a row that fits no cell is noticed now.
    auto runs = db->ListRuns();
    if (!runs) return ReportError(runs.error());
    std::map<std::string, int> per_cell;
    int nowhere = 0;
    for (const auto& r : *runs) {
      if (db::ImportOrigin(r.spec) != source) continue;
      auto task = tasks.Find(r.spec.task);
      if (!task) continue;
      categories::RunProperties p;
      p.task = *task;
      p.pipeline = {*categories::ParseDistractor(r.spec.distractor),
                    *categories::ParseCentring(r.spec.centring),
                    *categories::ParseAugmentation(r.spec.augmentation)};
      const auto in = cells->CellsOf(p);
      if (in.empty()) ++nowhere;
      for (const auto* c : in) ++per_cell[c->id];
    }
    std::vector<std::string> parts;
    for (const auto& [id, n] : per_cell) parts.push_back(fmt::format("{} ({})", id, n));
    fmt::print("imported {} {} row(s) from '{}' as source '{}' (import {}); cells: {}\n",
               summary->rows, summary->format, file_, source, summary->import_id,
               parts.empty() ? "none" : fmt::format("{}", fmt::join(parts, ", ")));
    if (nowhere > 0) {
      fmt::print(stderr, "evalharness: warning: {} imported run(s) belong to no cell\n", nowhere);
    }
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string file_, source_, format_ = "auto";
};

}  // namespace

std::unique_ptr<Command> MakeImportCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<ImportCommand>(app, common);
}

}  // namespace eh::harness
