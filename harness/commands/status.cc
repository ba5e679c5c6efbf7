// `evalharness status [--db DB] [--shard-dir DIR] [--slurm JOBID]`: how many runs are done,
// running, failed and pending, read from the database, its shards and (with --slurm) squeue,
// with each run's newest checkpoint and its warnings.
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/runner.h"
#include "harness/slurm.h"
#include "harness/table.h"
#include "results_db/database.h"
#include "results_db/layout.h"
#include "results_db/merge.h"

namespace eh::harness {
namespace {

namespace fs = std::filesystem;

using Warn = std::function<void(const std::string&)>;

// "12.3 MB": a checkpoint's size, in decimal units as `du --si` and `ls -lh --si` print them.
std::string FormatBytes(int64_t bytes) {
  const double b = static_cast<double>(bytes);
  if (b >= 1e9) return fmt::format("{:.1f} GB", b / 1e9);
  if (b >= 1e6) return fmt::format("{:.1f} MB", b / 1e6);
  if (b >= 1e3) return fmt::format("{:.1f} kB", b / 1e3);
  return fmt::format("{} B", bytes);
}

// How far an unfinished run is: the training steps its stored episodes reached, of its budget,
// and the time those episodes took (training and evaluation alike), which the estimate of the
// rest extrapolates at the same pace.
struct Progress {
  int64_t steps = 0;
  int64_t budget = 0;
  double wall_s = 0;

  // The seconds left at the pace so far; none before the first training episode is stored.
  std::optional<double> EtaSeconds() const {
    if (steps <= 0 || budget <= 0 || wall_s <= 0) return std::nullopt;
    return wall_s * static_cast<double>(std::max<int64_t>(0, budget - steps)) /
           static_cast<double>(steps);
  }

  // "12000/100000 steps (12%), about 3h20m left".
  std::string Text() const {
    std::string out = fmt::format(
        "{}/{} steps ({:.0f}%)", steps, budget,
        budget > 0 ? 100.0 * static_cast<double>(steps) / static_cast<double>(budget) : 0.0);
    if (auto eta = EtaSeconds()) out += ", about " + FormatDuration(*eta) + " left";
    return out;
  }
};

// What the stored rows add to each run's state: its newest checkpoint, if it has one, and, for a
// run that is not done, its progress.
struct StoredDetails {
  std::map<db::RunKey, db::CheckpointRecord> checkpoints;
  std::map<db::RunKey, Progress> progress;
};

// Each run's StoredDetails, read from the file its state came from (the database or the run's
// shard). Each file is opened once and closed before the next, so a folder of thousands of
// shards never holds thousands of descriptors. A file that cannot be read is reported and its
// runs show neither: their states still stand.
StoredDetails ReadStoredDetails(const std::map<db::RunKey, db::SightedRun>& states,
                                const Warn& warn) {
  std::map<std::string, std::vector<std::pair<db::RunKey, const db::SightedRun*>>> by_file;
  for (const auto& [key, state] : states) by_file[state.where].emplace_back(key, &state);
  StoredDetails out;
  for (const auto& [path, runs] : by_file) {
    auto db = db::Database::Open(path, db::OpenMode::kReadOnly, 5000);
    if (!db) {
      warn(fmt::format("no checkpoints or progress read from '{}': {}", path, db.error().message));
      continue;
    }
    for (const auto& [key, state] : runs) {
      auto latest = db->LatestCheckpoint(state->run.id);
      if (!latest) {
        warn(fmt::format("no checkpoints read from '{}': {}", path, latest.error().message));
        break;
      }
      if (*latest) out.checkpoints.emplace(key, std::move(**latest));
      if (state->run.status == db::RunStatus::kDone) continue;
      auto episodes = db->Episodes(state->run.id);
      if (!episodes) {
        warn(fmt::format("no progress read from '{}': {}", path, episodes.error().message));
        break;
      }
      Progress p;
      p.budget = state->run.spec.budget_steps;
      p.steps = TrainStepsOf(*episodes);
      for (const auto& e : *episodes) p.wall_s += e.wall_s;
      out.progress.emplace(key, p);
    }
  }
  return out;
}

class StatusCommand final : public Command {
 public:
  StatusCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand(
        "status", "Runs done / running / failed / pending, in the database, shards or Slurm");
    app_->add_option("--shard-dir", shard_dir_,
                     "Folder of shard databases (default: <db>.shards, when it exists)");
    app_->add_option("--slurm", job_id_,
                     "A job array submitted by `run --backend slurm`: its plan's runs, with "
                     "Slurm's view of each task");
    app_->add_option("--stale-after", stale_after_s_,
                     "Seconds without heartbeat after which a running run counts as interrupted");
    AddEnumOption(app_, "--format", &format_, kOutputFormatNames,
                  OutputFormatNames({OutputFormat::kTable, OutputFormat::kJson}), "table | json");
  }

  int Execute() override {
    std::error_code ec;
    std::string db_path = common_.db_path;
    if (fs::is_directory(db_path, ec)) {
      // --db naming a folder of shards: there is no merged database.
      if (shard_dir_.empty()) shard_dir_ = db_path;
      db_path.clear();
    } else if (shard_dir_.empty()) {
      shard_dir_ = db::DefaultShardDir(db_path);
    }
    const bool have_db = !db_path.empty() && fs::exists(db_path, ec);
    const bool have_shards = fs::is_directory(shard_dir_, ec);
    std::vector<std::string> shards;
    if (have_shards) {
      auto listed = db::ListShards(shard_dir_);
      if (!listed) return ReportError(listed.error());
      shards = std::move(*listed);
    }
    auto warn = [](const std::string& w) { fmt::print(stderr, "evalharness: warning: {}\n", w); };
    const double now = db::NowSeconds();
    TextTable table;
    table.header = {"run", "agent", "task", "seed", "state", "detail"};
    int counts[4] = {0, 0, 0, 0};
    nlohmann::json rows = nlohmann::json::array();
    // `checkpoint` and `warning` come from the run's stored row (none for a run stored nowhere);
    // the table puts them after the detail, the JSON in fields of their own.
    auto add = [&](const std::string& label, const std::string& agent, const std::string& task,
                   int64_t seed, slurm::RunStanding state, const std::string& detail,
                   const db::CheckpointRecord* checkpoint, const std::string& warning,
                   const Progress* progress) {
      ++counts[static_cast<int>(state)];
      std::string shown = detail;
      auto also = [&shown](const std::string& more) {
        shown += (shown.empty() ? "" : "; ") + more;
      };
      // A running run's steps of its budget and the time left; a waiting one's steps so far.
      nlohmann::json pj = nullptr;
      if (progress && (state == slurm::RunStanding::kRunning || progress->steps > 0)) {
        if (state == slurm::RunStanding::kRunning) {
          also(progress->Text());
        } else {
          also(fmt::format("{}/{} steps stored", progress->steps, progress->budget));
        }
        const auto eta = progress->EtaSeconds();
        pj = {{"env_steps", progress->steps},
              {"budget_steps", progress->budget},
              {"eta_s", eta ? nlohmann::json(*eta) : nlohmann::json()}};
      }
      nlohmann::json cp = nullptr;
      if (checkpoint) {
        also(fmt::format("checkpoint at {} steps ({})", checkpoint->env_steps,
                         FormatBytes(checkpoint->bytes)));
        cp = {{"env_steps", checkpoint->env_steps},
              {"path", checkpoint->path},
              {"bytes", checkpoint->bytes},
              {"write_s", checkpoint->write_s}};
      }
      if (!warning.empty()) also("warning: " + warning);
      table.rows.push_back(
          {label, agent, task, std::to_string(seed), slurm::ToString(state), shown});
      rows.push_back({{"run", label},
                      {"agent", agent},
                      {"task", task},
                      {"seed", seed},
                      {"state", slurm::ToString(state)},
                      {"detail", detail},
                      {"checkpoint", cp},
                      {"progress", pj},
                      {"warning", warning}});
    };
    // The stored row's checkpoint and warning for `add`, where the run is stored.
    StoredDetails details;
    auto add_stored = [&](const std::string& label, const std::string& agent,
                          const std::string& task, int64_t seed, slurm::RunStanding state,
                          const std::string& detail, const db::RunKey& key,
                          const db::SightedRun* stored) {
      const auto cp = details.checkpoints.find(key);
      const auto pr = details.progress.find(key);
      add(label, agent, task, seed, state, detail,
          cp == details.checkpoints.end() ? nullptr : &cp->second,
          stored ? stored->run.warning : "", pr == details.progress.end() ? nullptr : &pr->second);
    };
    if (!job_id_.empty()) {
      if (job_id_.find_first_not_of("0123456789") != std::string::npos) {
        return ReportError(Error{ErrorCode::kInvalidArgument,
                                 fmt::format("--slurm takes the array's job id as `run --backend "
                                             "slurm` printed it (digits only), not '{}'",
                                             job_id_)});
      }
      if (!have_shards) {
        return ReportError(Error{ErrorCode::kNotFound,
                                 fmt::format("no shard folder '{}' (give the --db or --shard-dir "
                                             "the job was submitted with)",
                                             shard_dir_)});
      }
      auto record = slurm::ReadJobRecord(shard_dir_, job_id_);
      if (!record) return ReportError(record.error());
      auto plan = slurm::LoadPlanFile(record->plan_path);
      if (!plan) return ReportError(plan.error());
      // Slurm first, then the shards: a task that ends in between is then seen done, not failed.
      auto tasks = slurm::QueryArray(job_id_);
      if (!tasks) return ReportError(tasks.error());
      // Only the shards of this array's runs: the folder may hold many from other arrays.
      std::vector<std::string> mine;
      for (const int64_t i : record->indices) {
        if (i < 0 || static_cast<size_t>(i) >= plan->size()) continue;
        const std::string path = slurm::ShardPath(shard_dir_, (*plan)[static_cast<size_t>(i)]);
        if (fs::exists(path, ec)) mine.push_back(path);
      }
      auto states = db::CollectSightedRuns(have_db ? db_path : "", mine, warn);
      if (!states) return ReportError(states.error());
      details = ReadStoredDetails(*states, warn);
      for (const auto& c :
           slurm::ClassifyRuns(*plan, record->indices, *states, &*tasks, now, stale_after_s_)) {
        const auto& r = (*plan)[static_cast<size_t>(c.index)];
        std::string detail = c.detail;
        if (c.state == slurm::RunStanding::kFailed) {
          detail += "; log " + slurm::TaskLogPath(record->log_dir, job_id_, c.index);
        }
        const db::RunKey key = slurm::KeyOfConfig(r);
        const auto stored = states->find(key);
        add_stored(std::to_string(c.index), r.agent, r.task, static_cast<int64_t>(r.seed), c.state,
                   detail, key, stored == states->end() ? nullptr : &stored->second);
      }
    } else {
      if (!have_db && !have_shards) {
        return ReportError(Error{ErrorCode::kNotFound,
                                 fmt::format("no results database at '{}' and no shard folder '{}'",
                                             db_path, shard_dir_)});
      }
      auto states = db::CollectSightedRuns(have_db ? db_path : "", shards, warn);
      if (!states) return ReportError(states.error());
      details = ReadStoredDetails(*states, warn);
      for (const auto& [key, state] : *states) {
        const auto c = slurm::ClassifyStoredRun(&state, now, stale_after_s_);
        const auto& s = state.run.spec;
        add_stored(key.config_hash + "-s" + std::to_string(key.seed), s.agent, s.task, s.seed,
                   c.state, c.detail, key, &state);
      }
    }
    const int total = counts[0] + counts[1] + counts[2] + counts[3];
    if (format_ == OutputFormat::kJson) {
      const nlohmann::json doc = {{"done", counts[0]},   {"running", counts[1]},
                                  {"failed", counts[2]}, {"pending", counts[3]},
                                  {"total", total},      {"runs", rows}};
      fmt::print("{}\n", doc.dump(2));
      return kExitOk;
    }
    fmt::print("done {}  running {}  failed {}  pending {}  (of {})\n", counts[0], counts[1],
               counts[2], counts[3], total);
    TextTable unfinished;
    unfinished.header = table.header;
    for (const auto& row : table.rows) {
      if (row[4] != "done") unfinished.rows.push_back(row);
    }
    if (!unfinished.rows.empty()) fmt::print("{}", FormatAligned(unfinished));
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string shard_dir_;
  std::string job_id_;
  double stale_after_s_ = 30;
  OutputFormat format_ = OutputFormat::kTable;
};

}  // namespace

std::unique_ptr<Command> MakeStatusCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<StatusCommand>(app, common);
}

}  // namespace eh::harness
