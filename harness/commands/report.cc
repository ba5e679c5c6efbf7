// `evalharness report`: per-category, per-agent normalised scores with bootstrap intervals.
#include "reports/report.h"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "categories/category.h"
#include "common/files.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/run/fault.h"
#include "harness/table.h"
#include "reports/html.h"
#include "reports/import.h"
#include "results_db/database.h"
#include "results_db/merge.h"

namespace eh::harness {
namespace {

class ReportCommand final : public Command {
 public:
  ReportCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("report", "Per-category report of normalised final scores");
    app_->add_option("--category", options_.categories,
                     "Cells to report (repeatable; default: all with runs)")
        ->delimiter(',');
    app_->add_option("--agents", options_.agents, "Agents to include (comma-separated)")
        ->delimiter(',');
    app_->add_option("--group-by", options_.group_by,
                     "Pool variants over these settings (comma-separated: version, steps, "
                     "source, render, observation or an agent_config key such as precision); "
                     "by default every variant of an agent is its own row")
        ->delimiter(',');
    auto* at = app_->add_option("--at", options_.at_steps,
                                "Score every run at its last evaluation at or below this many env "
                                "steps (default: its final evaluation)")
                   ->check(CLI::PositiveNumber);
    app_->add_flag("--include-unfinished", options_.include_unfinished,
                   "With --at: also score pending and running runs whose evaluations, as their "
                   "newest checkpoint seals them, have reached that step")
        ->needs(at);
    AddEnumOption(app_, "--format", &format_, kOutputFormatNames,
                  OutputFormatNames({OutputFormat::kMarkdown, OutputFormat::kJson,
                                     OutputFormat::kCsv, OutputFormat::kHtml}),
                  "md | json | csv | html (self-contained, with plots)");
    app_->add_option("--out", out_, "Write the report here instead of standard output");
    app_->add_flag("--per-run", per_run_,
                   "With --format csv: the task x run matrix (one row per scored run: id, "
                   "seed, score, return) instead of the aggregates");
    app_->add_option("--reps", options_.bootstrap.replications, "Bootstrap replications")
        ->check(CLI::Range(100, 10000000));
    app_->add_option("--bootstrap-seed", options_.bootstrap.seed, "Bootstrap seed");
    app_->add_option("--interval", interval_, "Interval method: percentile | basic | bca")
        ->check(CLI::IsMember(reports::kIntervalMethodNames.Names()));
    app_->add_option("--confidence", options_.bootstrap.confidence, "Confidence level")
        ->check(CLI::Range(0.5, 0.999));
    app_->add_flag("--task-bootstrap", options_.bootstrap.task_bootstrap,
                   "Also resample tasks (models a larger task population)");
    app_->add_option("--comparison-reps", options_.comparison_replications,
                     "Replications for profiles, P(X > Y) and learning curves (default 2000)")
        ->check(CLI::Range(100, 1000000));
    app_->add_option("--normalisation", normalisation_file_,
                     "CSV of per-task overrides: task,random,reference,source");
  }

  int Execute() override {
    auto context = LoadTaskContext(common_);
    if (!context) return ReportError(context.error());
    const categories::CategorySet* cells = &context->cells;
    auto db = OpenResults();
    if (!db) return ReportError(db.error());
    if (auto m = reports::ParseIntervalMethod(interval_); m) {
      options_.bootstrap.method = *m;
    } else {
      return ReportError(m.error());
    }
    if (!normalisation_file_.empty()) {
      auto o = reports::LoadNormalisationOverrides(normalisation_file_, context->tasks.table());
      if (!o) return ReportError(o.error());
      options_.overrides = std::move(*o);
    }
    if (per_run_ && format_ != OutputFormat::kCsv) {
      return ReportError(
          Error{ErrorCode::kInvalidArgument, "--per-run is a CSV view: give --format csv too"});
    }
    auto report = reports::BuildReport(*db, context->tasks.table(), *cells, options_);
    if (!report) return ReportError(report.error());
    std::string text;
    if (format_ == OutputFormat::kHtml) {
      auto html = reports::ToHtml(*report);
      if (!html) return ReportError(html.error());
      text = std::move(*html);
    } else if (format_ == OutputFormat::kJson) {
      text = reports::ToJson(*report).dump(2) + "\n";
    } else if (format_ == OutputFormat::kCsv) {
      text = per_run_ ? reports::ToPerRunCsv(*report) : reports::ToCsv(*report);
    } else {
      text = reports::ToMarkdown(*report);
    }
    if (out_.empty()) {
      fmt::print("{}", text);
      return kExitOk;
    }
    // Written beside the target and renamed, so a crash never leaves half a report, nor a
    // full disk a half-written temporary file.
    const int fault = FaultPlan::FromEnvironment().WriteFault(FaultPoint::kReportWrite);
    if (auto st = WriteFileAtomically(out_, text, 0644, FolderPolicy::kMustExist, fault); !st)
      return ReportError(st.error());
    return kExitOk;
  }

 private:
  // The database, read-only; a folder of shards (--db DIR) is merged in memory first.
  Result<db::Database> OpenResults() {
    std::error_code ec;
    if (!std::filesystem::is_directory(common_.db_path, ec)) {
      return db::Database::Open(common_.db_path, db::OpenMode::kReadOnly);
    }
    auto shards = db::ListShards(common_.db_path);
    EH_TRY(shards);
    if (shards->empty()) {
      return Fail(ErrorCode::kNotFound,
                  fmt::format("no shard databases (*.db) in '{}'", common_.db_path));
    }
    return db::MergeIntoMemory(
        *shards, [](const std::string& w) { fmt::print(stderr, "evalharness: warning: {}\n", w); });
  }

  const CommonOptions& common_;
  reports::ReportOptions options_;
  OutputFormat format_ = OutputFormat::kMarkdown;
  std::string out_;
  bool per_run_ = false;  // --per-run
  std::string interval_ = "percentile";
  std::string normalisation_file_;
};

}  // namespace

std::unique_ptr<Command> MakeReportCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<ReportCommand>(app, common);
}

}  // namespace eh::harness
