#include "harness/slurm/slurm_backend.h"

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "common/files.h"
#include "harness/exit_codes.h"
#include "results_db/database.h"
#include "results_db/merge.h"

namespace eh::harness {
namespace {

namespace fs = std::filesystem;

// The running binary as the nodes will start it: /proc/self/exe, which survives any cwd.
Result<std::string> SelfPath() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return Fail(ErrorCode::kInternal, "cannot read /proc/self/exe: " + ec.message());
  return p.string();
}

std::string Describe(const RunConfig& r, int64_t index) {
  return fmt::format("run {} ({} {} seed {})", index, r.agent, r.task, r.seed);
}

}  // namespace

Result<SubmitOutcome> SubmitPlan(const std::vector<RunConfig>& runs, const std::string& plan_text,
                                 const SlurmSubmission& options,
                                 const std::function<void(const std::string&)>& note) {
  auto user_args = slurm::SplitArgs(options.slurm_args);
  EH_TRY(user_args);
  std::error_code ec;
  const std::string shard_dir = fs::absolute(options.shard_dir, ec).lexically_normal().string();
  const std::string log_dir = shard_dir + "/logs";
  fs::create_directories(log_dir, ec);
  if (ec) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("cannot create '{}': {}", log_dir, ec.message()));
  }
  // One plan is one file: resubmitting the same plan rewrites identical bytes, and a different
  // plan never changes what the tasks of an earlier array read.
  const std::string plan_hash = db::ConfigHash(plan_text);
  const std::string plan_path = fmt::format("{}/plan-{}.json", shard_dir, plan_hash);
  if (auto st = WriteFileAtomically(plan_path, plan_text, 0644); !st)
    return tl::unexpected(st.error());

  auto shards = db::ListShards(shard_dir);
  EH_TRY(shards);
  // A corrupt shard would fail its task again: move it aside so the task starts from nothing.
  std::set<std::string> corrupt;
  for (const auto& path : *shards) {
    auto ok = db::OpenShard(path);
    if (!ok) {
      // A task killed inside a commit leaves a hot journal that only a writing connection rolls
      // back (a read-only one cannot): let one try before calling the file corrupt.
      if (auto rw = db::Database::Open(path, db::OpenMode::kReadWrite, 5000, db::Links::kRefuse)) {
        ok = db::OpenShard(path);
      }
    }
    if (!ok) {
      const std::string aside = fmt::format("{}.corrupt-{:.0f}", path, db::NowSeconds());
      std::error_code rename_ec;
      fs::rename(path, aside, rename_ec);
      for (const char* suffix : {"-wal", "-shm", "-journal"}) fs::remove(path + suffix, rename_ec);
      note(fmt::format("{}; moved aside to '{}', its run is resubmitted", ok.error().message,
                       aside));
      corrupt.insert(path);
    }
  }
  std::vector<std::string> usable;
  for (const auto& p : *shards) {
    if (!corrupt.count(p)) usable.push_back(p);
  }
  std::error_code exists_ec;
  const std::string db_path =
      !options.db_path.empty() && fs::is_regular_file(options.db_path, exists_ec) ? options.db_path
                                                                                  : "";
  auto states = db::CollectSightedRuns(db_path, usable, note);
  EH_TRY(states);

  SubmitOutcome out;
  std::vector<int64_t> todo;
  const double now = db::NowSeconds();
  for (size_t i = 0; i < runs.size(); ++i) {
    const auto it = states->find(slurm::KeyOfConfig(runs[i]));
    const auto c = slurm::ClassifyStoredRun(it == states->end() ? nullptr : &it->second, now,
                                            options.stale_after_s);
    if (c.state == slurm::RunStanding::kDone) {
      ++out.already_done;
    } else if (c.state == slurm::RunStanding::kRunning) {
      ++out.running_elsewhere;
      note(fmt::format("{} is being written by a live task ({}, in '{}'); not resubmitted",
                       Describe(runs[i], static_cast<int64_t>(i)), c.detail, it->second.where));
    } else {
      todo.push_back(static_cast<int64_t>(i));
    }
  }
  out.record.plan_path = plan_path;
  out.record.shard_dir = shard_dir;
  out.record.indices = todo;
  out.record.log_dir = log_dir;
  if (todo.empty()) return out;

  auto self = SelfPath();
  EH_TRY(self);
  const std::string script_path = fmt::format("{}/job-{}.sh", shard_dir, plan_hash);
  const std::string script = slurm::JobScript({*self, plan_path, shard_dir, options.execute});
  EH_TRY(WriteFileAtomically(script_path, script, 0755));
  slurm::SubmitRequest req;
  req.script_path = script_path;
  req.array = slurm::ArraySpec(todo, options.array_max);
  req.job_name = options.job_name;
  req.output_pattern = slurm::LogPattern(log_dir);
  for (const auto i : todo) {
    req.cpus_per_task = std::max(req.cpus_per_task, runs[static_cast<size_t>(i)].threads);
  }
  req.user_args = *user_args;
  auto id = slurm::Submit(req);
  EH_TRY(id);
  out.record.job_id = *id;
  out.record.submitted_at = db::NowSeconds();
  EH_TRY(slurm::WriteJobRecord(out.record));
  return out;
}

Result<FollowSummary> FollowArray(const slurm::JobRecord& record,
                                  const std::vector<RunConfig>& runs, bool progress_bar,
                                  double poll_s, double stale_after_s) {
  const auto start = std::chrono::steady_clock::now();
  std::string last_line;
  const auto quiet = [](const std::string&) {};
  for (;;) {
    // Slurm first, then the shards: a task ending in between is then seen done, not failed.
    auto tasks = slurm::QueryArray(record.job_id);
    EH_TRY(tasks);
    // Only the shards of this array's runs: a folder may hold thousands from earlier arrays.
    std::vector<std::string> shards;
    std::error_code ec;
    for (const int64_t i : record.indices) {
      if (i < 0 || static_cast<size_t>(i) >= runs.size()) continue;
      const std::string path = slurm::ShardPath(record.shard_dir, runs[static_cast<size_t>(i)]);
      if (fs::exists(path, ec)) shards.push_back(path);
    }
    auto states = db::CollectSightedRuns("", shards, quiet);
    EH_TRY(states);
    const auto classified = slurm::ClassifyRuns(runs, record.indices, *states, &*tasks,
                                                db::NowSeconds(), stale_after_s);
    int64_t n[4] = {0, 0, 0, 0};
    for (const auto& c : classified) ++n[static_cast<int>(c.state)];
    const int64_t total = static_cast<int64_t>(classified.size());
    // squeue may not list a job for a moment after sbatch returns: no verdict in the first 10 s.
    const bool young = std::chrono::steady_clock::now() - start < std::chrono::seconds(10);
    const bool unseen = tasks->empty() && young && n[0] < total;
    const bool over = !unseen && n[1] == 0 && n[3] == 0;
    const std::string line = fmt::format("job {}: {}/{} done, {} running, {} pending, {} failed",
                                         record.job_id, n[0], total, n[1], n[3], n[2]);
    if (progress_bar) {
      constexpr int kWidth = 30;
      const int filled = total ? static_cast<int>(kWidth * (n[0] + n[2]) / total) : kWidth;
      fmt::print(stderr, "\r[{}{}] {}\033[K", std::string(filled, '#'),
                 std::string(kWidth - filled, '.'), line);
      if (over) fmt::print(stderr, "\n");
    } else if (line != last_line) {
      fmt::print(stderr, "evalharness: {}\n", line);
    }
    last_line = line;
    if (over) {
      FollowSummary s;
      s.done = n[0];
      s.failed = n[2];
      for (const auto& c : classified) {
        if (c.state != slurm::RunStanding::kFailed) continue;
        s.failures.push_back(
            fmt::format("{}: {}; log {}", Describe(runs[static_cast<size_t>(c.index)], c.index),
                        c.detail, slurm::TaskLogPath(record.log_dir, record.job_id, c.index)));
      }
      return s;
    }
    // Every poll opens each shard once: poll large arrays less often.
    const double wait_s = poll_s + static_cast<double>(record.indices.size()) / 100.0;
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int64_t>(wait_s * 1000)));
  }
}

int RunOnSlurm(const std::vector<RunConfig>& runs, const std::string& plan_text,
               const SlurmSubmission& options) {
  auto outcome = SubmitPlan(runs, plan_text, options, [](const std::string& n) {
    fmt::print(stderr, "evalharness: warning: {}\n", n);
  });
  if (!outcome) return ReportError(outcome.error());
  const auto& rec = outcome->record;
  if (rec.job_id.empty()) {
    fmt::print(stderr,
               "evalharness: nothing to submit: {} of {} run(s) done, {} being written by live "
               "tasks\n",
               outcome->already_done, runs.size(), outcome->running_elsewhere);
    return kExitOk;
  }
  fmt::print("{}\n", rec.job_id);
  std::fflush(stdout);
  fmt::print(stderr,
             "evalharness: submitted Slurm job array {} with {} task(s) ({} run(s) already done, "
             "{} running elsewhere); shards in {}\n"
             "evalharness: follow with `evalharness status --shard-dir {} --slurm {}`, then "
             "`evalharness merge {} --into {}`\n",
             rec.job_id, rec.indices.size(), outcome->already_done, outcome->running_elsewhere,
             rec.shard_dir, slurm::ShellQuote(rec.shard_dir), rec.job_id,
             slurm::ShellQuote(rec.shard_dir), slurm::ShellQuote(options.db_path));
  if (!options.wait) return kExitOk;
  auto summary = FollowArray(rec, runs, options.progress_bar, 2.0, options.stale_after_s);
  if (!summary) return ReportError(summary.error());
  fmt::print(stderr, "evalharness: job {} ended: {} done, {} failed\n", rec.job_id, summary->done,
             summary->failed);
  for (const auto& f : summary->failures) fmt::print(stderr, "  failed: {}\n", f);
  return summary->failed ? kExitRunsFailed : kExitOk;
}

}  // namespace eh::harness
