// `evalharness run-cell`: executes one run in this process. The pool starts one per run; a
// cluster scheduler can start them directly from an exported plan. The command keeps its name for
// users, but it runs one run: "cell" elsewhere means a category × suite.
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "categories/tasks.h"
#include "harness/commands/commands.h"
#include "harness/diagnostics/versions.h"
#include "harness/exit_codes.h"
#include "harness/run/run_config.h"
#include "harness/run/runner.h"
#include "harness/run/stop_signal.h"
#include "harness/slurm/slurm.h"
#include "results_db/database.h"

namespace eh::harness {
namespace {

class RunCellCommand final : public Command {
 public:
  RunCellCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("run-cell",
                              "Execute one planned run, not a category × suite cell (resuming it "
                              "if interrupted)");
    auto* id = app_->add_option("--run-id", run_id_, "A run already in the database");
    auto* plan =
        app_->add_option("--plan", plan_path_, "A plan from `run --dry-run --format json`");
    app_->add_option("--index", index_, "Which run of the plan (0-based)")->needs(plan);
    app_->add_option("--shard-dir", shard_dir_,
                     "Store the run in its own shard database in this folder (named by the "
                     "run's settings hash and seed) instead of --db; for cluster tasks")
        ->needs(plan);
    id->excludes(plan);
    app_->add_flag("--quiet", quiet_, "Print nothing but errors");
    app_->add_option("--stale-after", options_.stale_after_s,
                     "Seconds without heartbeat after which another owner counts as dead");
    app_->add_option("--checkpoint-every", options_.checkpoint_every,
                     "Learners: training env steps between checkpoints, besides the one after "
                     "each evaluation (0: only those)")
        ->check(CLI::NonNegativeNumber);
    app_->add_flag("--keep-checkpoints", options_.keep_checkpoints,
                   "Keep a learner's last checkpoint when the run is done");
  }

  int Execute() override {
    db_path_ = common_.db_path;
    if (run_id_ < 0 && plan_path_.empty()) {
      return ReportError(Error{ErrorCode::kInvalidArgument, "give --run-id or --plan/--index"});
    }
    if (!plan_path_.empty()) {
      auto id = RegisterFromPlan();
      if (!id) return ReportError(id.error());
      run_id_ = *id;
    }
    WorkerIdentity me{HostName(), static_cast<int64_t>(getpid()), Versions().dump()};
    // SIGTERM (what Slurm sends a preempted or timed-out job, what `run` sends its workers on
    // Ctrl-C) and SIGINT stop the run at its next episode boundary, a learner after a
    // checkpoint; a second signal ends the process at once.
    const StopSignalScope stop_scope;
    options_.stop_signal = &StopSignalScope::signal();
    std::string failure;
    auto outcome =
        ExecuteRun(db_path_, run_id_, me, options_, &failure, [this](const db::EpisodeRecord& e) {
          if (!quiet_) {
            fmt::print("run {} {} episode {}: return {:.3f} over {} steps ({:.2f} s)\n", run_id_,
                       db::ToString(e.phase), e.index, e.episode_return, e.length, e.wall_s);
          }
        });
    if (!outcome) return ReportError(outcome.error());
    switch (*outcome) {
      case RunOutcome::kCompleted:
      case RunOutcome::kAlreadyDone:
        return kExitOk;
      case RunOutcome::kBusy:
        if (!quiet_) fmt::print(stderr, "run {} is owned by another live process\n", run_id_);
        return kExitBusy;
      case RunOutcome::kFailed:
        fmt::print(stderr, "evalharness: run {} failed: {}\n", run_id_, failure);
        return kExitRunsFailed;
      case RunOutcome::kInterrupted:
        fmt::print(stderr,
                   "evalharness: run {} stopped by signal {}; it resumes where it left off\n",
                   run_id_, options_.stop_signal->load());
        return kExitInterrupted;
    }
    return kExitInternal;
  }

 private:
  Result<int64_t> RegisterFromPlan() {
    std::ifstream in(plan_path_);
    if (!in) return Fail(ErrorCode::kNotFound, "cannot read plan '" + plan_path_ + "'");
    std::stringstream buf;
    buf << in.rdbuf();
    auto doc = nlohmann::json::parse(buf.str(), nullptr, false);
    if (doc.is_discarded() || !doc.contains("runs") || !doc.at("runs").is_array()) {
      return Fail(ErrorCode::kInvalidArgument, plan_path_ + ": not a plan (no 'runs' list)");
    }
    const auto& runs = doc.at("runs");
    if (index_ < 0 || static_cast<size_t>(index_) >= runs.size()) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("--index {} outside the plan's {} runs", index_, runs.size()));
    }
    auto config = RunConfigFromJson(runs[static_cast<size_t>(index_)]);
    EH_TRY(config);
    // A plan's registered tasks carry their command; their tags come from the registrations.
    auto tasks = suites::TaskCatalogue::Load(common_.tasks_file);
    EH_TRY(tasks);
    if (!shard_dir_.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(shard_dir_, ec);
      if (ec) {
        return Fail(ErrorCode::kDatabase,
                    fmt::format("cannot create shard folder '{}': {}", shard_dir_, ec.message()));
      }
      db_path_ = slurm::ShardPath(shard_dir_, *config);
    }
    // A shard's name is the harness's own: a link planted there is refused, never followed.
    auto db = db::Database::Open(db_path_, db::OpenMode::kReadWrite, 60000,
                                 shard_dir_.empty() ? db::Links::kFollow : db::Links::kRefuse);
    EH_TRY(db);
    if (!shard_dir_.empty()) {
      // Shards live on the cluster's shared file system and are read from the login node while
      // the task writes them: no WAL there.
      EH_TRY(db->UseRollbackJournal());
    }
    return RegisterRun(*db, *config, tasks->table());
  }

  const CommonOptions& common_;
  std::string db_path_;  ///< --db, or the run's shard under --shard-dir
  std::string shard_dir_;
  int64_t run_id_ = -1;
  std::string plan_path_;
  int64_t index_ = -1;
  bool quiet_ = false;
  ExecuteOptions options_;  ///< --stale-after, --checkpoint-every, --keep-checkpoints
};

}  // namespace

std::unique_ptr<Command> MakeRunCellCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<RunCellCommand>(app, common);
}

}  // namespace eh::harness
