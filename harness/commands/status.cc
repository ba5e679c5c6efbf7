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
#include "harness/run/runner.h"
#include "harness/slurm/slurm.h"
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

// The runs status lists, as a table and as JSON: each added run counts towards its state.
class StatusListing {
 public:
  // One run. `checkpoint`, `warning` and `progress` come from the run's stored row (none for a
  // run stored nowhere); the table puts them after the detail, the JSON in fields of their own.
  void Add(const std::string& label, const std::string& agent, const std::string& task,
           int64_t seed, slurm::RunStanding state, const std::string& detail,
           const db::CheckpointRecord* checkpoint, const std::string& warning,
           const Progress* progress) {
    ++counts_[state];
    std::string shown = detail;
    auto also = [&shown](const std::string& more) { shown += (shown.empty() ? "" : "; ") + more; };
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
    if (state != slurm::RunStanding::kDone) {
      unfinished_.rows.push_back(
          {label, agent, task, std::to_string(seed), slurm::ToString(state), shown});
    }
    rows_.push_back({{"run", label},
                     {"agent", agent},
                     {"task", task},
                     {"seed", seed},
                     {"state", slurm::ToString(state)},
                     {"detail", detail},
                     {"checkpoint", cp},
                     {"progress", pj},
                     {"warning", warning}});
  }

  // Add with what `details` read for `key` from the run's stored row, where it is stored.
  void AddStored(const std::string& label, const std::string& agent, const std::string& task,
                 int64_t seed, slurm::RunStanding state, const std::string& detail,
                 const db::RunKey& key, const db::SightedRun* stored,
                 const StoredDetails& details) {
    const auto cp = details.checkpoints.find(key);
    const auto pr = details.progress.find(key);
    Add(label, agent, task, seed, state, detail,
        cp == details.checkpoints.end() ? nullptr : &cp->second, stored ? stored->run.warning : "",
        pr == details.progress.end() ? nullptr : &pr->second);
  }

  // The counts per state, then (table) the unfinished runs or (JSON) every run.
  void Print(OutputFormat format) const {
    const auto count = [this](slurm::RunStanding s) {
      const auto it = counts_.find(s);
      return it == counts_.end() ? 0 : it->second;
    };
    int total = 0;
    for (const auto& [state, n] : counts_) total += n;
    using S = slurm::RunStanding;
    if (format == OutputFormat::kJson) {
      nlohmann::json doc = nlohmann::json::object();
      for (const auto& [state, name] : slurm::kRunStandingNames.entries()) {
        doc[std::string(name)] = count(state);
      }
      doc["total"] = total;
      doc["runs"] = rows_;
      fmt::print("{}\n", doc.dump(2));
      return;
    }
    fmt::print("done {}  running {}  failed {}  pending {}  (of {})\n", count(S::kDone),
               count(S::kRunning), count(S::kFailed), count(S::kPending), total);
    if (!unfinished_.rows.empty()) fmt::print("{}", FormatAligned(unfinished_));
  }

 private:
  std::map<slurm::RunStanding, int> counts_;
  TextTable unfinished_{{"run", "agent", "task", "seed", "state", "detail"}, {}};
  nlohmann::json rows_ = nlohmann::json::array();
};

// Where status looks: the database and/or a folder of shards.
struct Sources {
  std::string db_path;  // "" when --db names a folder of shards
  std::string shard_dir;
  bool have_db = false;
  bool have_shards = false;
  std::vector<std::string> shards;  // the folder's shard files
};

void PrintWarning(const std::string& w) { fmt::print(stderr, "evalharness: warning: {}\n", w); }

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
    auto sources = FindSources();
    if (!sources) return ReportError(sources.error());
    StatusListing listing;
    const Status listed =
        job_id_.empty() ? ListStored(*sources, &listing) : ListSlurmJob(*sources, &listing);
    if (!listed) return ReportError(listed.error());
    listing.Print(format_);
    return kExitOk;
  }

 private:
  // The database and the shard folder (--db may name a folder of shards: no merged database).
  Result<Sources> FindSources() {
    std::error_code ec;
    Sources s;
    s.db_path = common_.db_path;
    s.shard_dir = shard_dir_;
    if (fs::is_directory(s.db_path, ec)) {
      if (s.shard_dir.empty()) s.shard_dir = s.db_path;
      s.db_path.clear();
    } else if (s.shard_dir.empty()) {
      s.shard_dir = db::DefaultShardDir(s.db_path);
    }
    s.have_db = !s.db_path.empty() && fs::exists(s.db_path, ec);
    s.have_shards = fs::is_directory(s.shard_dir, ec);
    if (s.have_shards) {
      EH_ASSIGN_OR_RETURN(s.shards, db::ListShards(s.shard_dir));
    }
    return s;
  }

  // Every run stored in the database or a shard, classified from its row.
  Status ListStored(const Sources& s, StatusListing* listing) {
    if (!s.have_db && !s.have_shards) {
      return Fail(ErrorCode::kNotFound,
                  fmt::format("no results database at '{}' and no shard folder '{}'", s.db_path,
                              s.shard_dir));
    }
    EH_ASSIGN_OR_RETURN(const auto states,
                        db::CollectSightedRuns(s.have_db ? s.db_path : "", s.shards, PrintWarning));
    const StoredDetails details = ReadStoredDetails(states, PrintWarning);
    const double now = db::NowSeconds();
    for (const auto& [key, state] : states) {
      const auto c = slurm::ClassifyStoredRun(&state, now, stale_after_s_);
      const auto& spec = state.run.spec;
      listing->AddStored(key.config_hash + "-s" + std::to_string(key.seed), spec.agent, spec.task,
                         spec.seed, c.state, c.detail, key, &state, details);
    }
    return {};
  }

  // The runs of one submitted job array, with Slurm's view of each task.
  Status ListSlurmJob(const Sources& s, StatusListing* listing) {
    if (job_id_.find_first_not_of("0123456789") != std::string::npos) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("--slurm takes the array's job id as `run --backend slurm` printed "
                              "it (digits only), not '{}'",
                              job_id_));
    }
    if (!s.have_shards) {
      return Fail(ErrorCode::kNotFound,
                  fmt::format("no shard folder '{}' (give the --db or --shard-dir the job was "
                              "submitted with)",
                              s.shard_dir));
    }
    EH_ASSIGN_OR_RETURN(const auto record, slurm::ReadJobRecord(s.shard_dir, job_id_));
    EH_ASSIGN_OR_RETURN(const auto plan, slurm::LoadPlanFile(record.plan_path));
    const double now = db::NowSeconds();
    // Slurm first, then the shards: a task that ends in between is then seen done, not failed.
    EH_ASSIGN_OR_RETURN(const auto tasks, slurm::QueryArray(job_id_));
    // Only the shards of this array's runs: the folder may hold many from other arrays.
    std::vector<std::string> mine;
    std::error_code ec;
    for (const int64_t i : record.indices) {
      if (i < 0 || static_cast<size_t>(i) >= plan.size()) continue;
      const std::string path = slurm::ShardPath(s.shard_dir, plan[static_cast<size_t>(i)]);
      if (fs::exists(path, ec)) mine.push_back(path);
    }
    EH_ASSIGN_OR_RETURN(const auto states,
                        db::CollectSightedRuns(s.have_db ? s.db_path : "", mine, PrintWarning));
    const StoredDetails details = ReadStoredDetails(states, PrintWarning);
    for (const auto& c :
         slurm::ClassifyRuns(plan, record.indices, states, &tasks, now, stale_after_s_)) {
      const auto& r = plan[static_cast<size_t>(c.index)];
      std::string detail = c.detail;
      if (c.state == slurm::RunStanding::kFailed) {
        detail += "; log " + slurm::TaskLogPath(record.log_dir, job_id_, c.index);
      }
      const db::RunKey key = slurm::KeyOfConfig(r);
      const auto stored = states.find(key);
      listing->AddStored(std::to_string(c.index), r.agent, r.task, static_cast<int64_t>(r.seed),
                         c.state, detail, key, stored == states.end() ? nullptr : &stored->second,
                         details);
    }
    return {};
  }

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
