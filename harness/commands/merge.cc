// `evalharness merge SHARD... --into DB`: folds shard databases (one per cluster task) into one
// results database, done runs with their episodes and checkpoint rows. Idempotent; unreadable
// shards and unfinished runs are skipped with a warning.
#include "results_db/merge.h"

#include <fmt/format.h>

#include <filesystem>

#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/run/fault.h"
#include "results_db/database.h"

namespace eh::harness {
namespace {

class MergeCommand final : public Command {
 public:
  explicit MergeCommand(CLI::App& app) {
    app_ = app.add_subcommand("merge", "Fold shard databases (from cluster tasks) into one");
    app_->add_option("shards", inputs_, "Shard files, or folders whose *.db files are shards")
        ->required();
    app_->add_option("--into", into_, "The database to merge into (created if missing)")
        ->required();
  }

  int Execute() override {
    std::vector<std::string> shards;
    std::error_code ec;
    const auto target_path = std::filesystem::weakly_canonical(into_, ec);
    for (const auto& in : inputs_) {
      if (std::filesystem::is_directory(in, ec)) {
        auto listed = db::ListShards(in);
        if (!listed) return ReportError(listed.error());
        if (listed->empty())
          fmt::print(stderr, "evalharness: warning: no *.db files in '{}'\n", in);
        shards.insert(shards.end(), listed->begin(), listed->end());
      } else if (std::filesystem::exists(in, ec)) {
        shards.push_back(in);
      } else {
        return ReportError(Error{ErrorCode::kNotFound, fmt::format("no shard at '{}'", in)});
      }
    }
    // The target may sit among its shards (`merge dir --into dir/all.db`): never merge it into
    // itself.
    std::vector<std::string> others;
    for (const auto& s : shards) {
      if (std::filesystem::weakly_canonical(s, ec) != target_path) others.push_back(s);
    }
    auto target = db::Database::Open(into_);
    if (!target) return ReportError(target.error());
    FaultPlan faults = FaultPlan::FromEnvironment();
    auto summary = db::MergeShards(
        *target, others,
        [](const std::string& w) { fmt::print(stderr, "evalharness: warning: {}\n", w); },
        [&faults] { return faults.WriteFault(FaultPoint::kMergeStore); });
    if (!summary) return ReportError(summary.error());
    const auto& c = summary->counts;
    fmt::print(stderr,
               "evalharness: merged {} shard(s) into {}: {} run(s) added, {} replaced an "
               "unfinished copy, {} already there; {} episode(s) and {} checkpoint(s) written; "
               "{} shard(s) skipped, {} unfinished run(s) left out\n",
               summary->shards_merged, into_, c.added, c.replaced, c.already_done, c.episodes,
               c.checkpoints, summary->shards_skipped, summary->runs_unfinished);
    return kExitOk;
  }

 private:
  std::vector<std::string> inputs_;
  std::string into_;
};

}  // namespace

std::unique_ptr<Command> MakeMergeCommand(CLI::App& app, const CommonOptions&) {
  return std::make_unique<MergeCommand>(app);
}

}  // namespace eh::harness
