#include "harness/run/pool.h"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <thread>

#include "common/names.h"
#include "common/process.h"
#include "harness/exit_codes.h"
#include "harness/run/runner.h"
#include "harness/run/stop_signal.h"
#include "harness/table.h"
#include "results_db/database.h"
#include "results_db/episode_journal.h"

namespace eh::harness {
namespace {

using Clock = std::chrono::steady_clock;

std::string SelfExe() {
  char buf[PATH_MAX] = {0};
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("evalharness");
}

// One `run-cell` worker for `run_id`. It dies with the parent: `kill -9` of the command leaves
// no orphan writing to the database. It stays in the command's process group, so a terminal's
// Ctrl-C reaches it too.
Result<Child> SpawnRun(const std::string& exe, const std::string& db_path, int64_t run_id,
                       const ExecuteOptions& execute) {
  ChildSpec spec;
  spec.argv = {exe, "run-cell", "--db", db_path, "--run-id", std::to_string(run_id), "--quiet"};
  for (std::string& a : CheckpointArgs(execute)) spec.argv.push_back(std::move(a));
  spec.die_with_parent = true;
  spec.signals = ChildSignals::kStopDefault;
  return Spawn(spec);
}

std::string Describe(db::Database& db, int64_t run_id) {
  auto r = db.GetRun(run_id);
  if (!r) return fmt::format("run {}", run_id);
  // The names come from the database, which anyone may have edited: escaped for the terminal.
  return fmt::format("run {} ({} {} seed {})", run_id, Printable(r->spec.agent),
                     Printable(r->spec.task), r->spec.seed);
}

// Progress in training env steps, read from the database (children write, the parent reads).
class Progress {
 public:
  Progress(db::Database& db, const std::vector<int64_t>& ids, bool bar, double line_every_s)
      : db_(db),
        ids_(ids.begin(), ids.end()),
        bar_(bar),
        start_(Clock::now()),
        line_every_(line_every_s) {
    for (int64_t id : ids) {
      if (auto r = db_.GetRun(id)) {
        budget_[id] = r->spec.budget_steps;
        total_ += r->spec.budget_steps;
      }
    }
    initial_ = Done();
  }

  void Update(int runs_finished, int runs_total) {
    // Without a terminal, a plain line every line_every_ instead of the redrawn bar.
    if (!bar_ && (line_every_ <= 0 ||
                  std::chrono::duration<double>(Clock::now() - last_line_).count() < line_every_)) {
      return;
    }
    const int64_t done = Done();
    const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double rate = static_cast<double>(done - initial_) / std::max(elapsed, 1e-9);
    const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : NAN;
    if (!bar_) {
      last_line_ = Clock::now();
      fmt::print(stderr,
                 "evalharness: {:.0f}% of the training steps, runs {}/{}, {:.0f} steps/s, ETA {}\n",
                 frac * 100, runs_finished, runs_total, rate, FormatDuration(eta));
      return;
    }
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    fmt::print(stderr, "\r[{}{}] {:3.0f}%  runs {}/{}  {:.0f} steps/s  ETA {}   ",
               std::string(static_cast<size_t>(filled), '#'),
               std::string(static_cast<size_t>(kWidth - filled), '.'), frac * 100, runs_finished,
               runs_total, rate, FormatDuration(eta));
    std::fflush(stderr);
  }

  void Finish() {
    if (bar_) fmt::print(stderr, "\n");
  }

 private:
  int64_t Done() {
    int64_t done = 0;
    if (auto p = db_.TrainProgress()) {
      for (const auto& [id, steps] : *p) {
        auto it = budget_.find(id);
        if (it != budget_.end()) done += std::min(steps, it->second);
      }
    }
    return done;
  }

  db::Database& db_;
  std::vector<int64_t> ids_;
  std::map<int64_t, int64_t> budget_;
  bool bar_;
  Clock::time_point start_;
  int64_t total_ = 0;
  int64_t initial_ = 0;
  double line_every_;
  Clock::time_point last_line_ = Clock::now();  ///< the first line comes line_every_ after start
};

// A worker process the pool started: its run, the run's claim count when it started (a higher
// count later means a claim since: the worker's own, or another process's), and its pid (-1
// for one that could not be started).
struct Worker {
  int64_t run_id = 0;
  int64_t attempts_at_start = 0;
  pid_t pid = -1;
};

// The pool's state while it runs: the runs waiting (each with the time it may start), the
// workers running, and what has happened so far.
class Pool {
 public:
  Pool(db::Database& db, const std::vector<int64_t>& run_ids, const PoolOptions& options)
      : db_(db),
        options_(options),
        exe_(SelfExe()),
        total_(static_cast<int>(run_ids.size())),
        progress_(db, run_ids, options.progress_bar, options.progress_every_s) {
    for (int64_t id : run_ids) queue_.emplace_back(id, Clock::now());
  }

  Result<PoolSummary> Run() {
    auto last_draw = Clock::now() - std::chrono::seconds(1);
    while (!queue_.empty() || !active_.empty()) {
      if (StopSignalScope::signal().load() != 0 && !summary_.interrupted) StopAll();
      EH_TRY(StartWorkers());
      if (ReapOne()) continue;
      if (Clock::now() - last_draw > std::chrono::milliseconds(500)) {
        progress_.Update(Finished(), total_);
        last_draw = Clock::now();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    progress_.Update(Finished(), total_);
    progress_.Finish();
    return summary_;
  }

 private:
  int Finished() const { return summary_.completed + summary_.already_done + summary_.failed; }

  // A stop request: no new workers, and SIGTERM to the running ones (each ends at an episode
  // boundary, a learner after a checkpoint); the pool keeps waiting for them.
  void StopAll() {
    summary_.interrupted = true;
    queue_.clear();
    for (auto& [pid, worker] : active_) worker.second.Kill(SIGTERM);
  }

  // Starts workers up to the limit; runs waiting on another owner wait their turn. Only a
  // failed fork is an error.
  Status StartWorkers() {
    while (!summary_.interrupted && static_cast<int>(active_.size()) < options_.workers &&
           !queue_.empty() && queue_.front().second <= Clock::now()) {
      const int64_t id = queue_.front().first;
      queue_.pop_front();
      auto r = db_.GetRun(id);
      if (r && r->status == db::RunStatus::kDone) {
        ++summary_.already_done;
        continue;
      }
      const int64_t attempts = r ? r->attempts : 0;
      auto child = SpawnRun(exe_, options_.db_path, id, options_.execute);
      if (!child && child.error().code == ErrorCode::kInternal) {
        return Fail(ErrorCode::kInternal, "fork failed");
      }
      if (!child) {
        // The program could not be started: what a worker that exits 127 before running means.
        OnWorkerEnd(Worker{id, attempts, -1}, ExitStatus{127, 0});
        continue;
      }
      const pid_t pid = child->pid();
      active_.emplace(pid, std::make_pair(Worker{id, attempts, pid}, std::move(*child)));
    }
    return {};
  }

  // Reaps one worker that has ended, if any: true when one had.
  bool ReapOne() {
    for (auto it = active_.begin(); it != active_.end(); ++it) {
      if (const auto status = it->second.second.Poll()) {
        const Worker ended = it->second.first;
        active_.erase(it);
        OnWorkerEnd(ended, *status);
        return true;
      }
    }
    return false;
  }

  // What a worker's end means for its run.
  void OnWorkerEnd(const Worker& worker, const ExitStatus& status) {
    const int64_t id = worker.run_id;
    const bool exited = status.exited();
    const int code = exited ? status.code : -1;
    if (exited && code == kExitBusy) {
      queue_.emplace_back(id, Clock::now() + std::chrono::seconds(2));
      return;
    }
    if (exited && code == kExitOk) {
      ++summary_.completed;
      if (!options_.progress_bar) {
        fmt::print(stderr, "[{}/{}] {} done\n", Finished(), total_, Describe(db_, id));
      }
      return;
    }
    // A worker that died (stopped, killed, crashed) may leave its last episodes in the run's
    // journal only: they are stored now, so `status` and `report` count them before a resume.
    // The file stays: only a run's owner removes it (another process may own the run now).
    (void)db::FoldJournal(db_, options_.db_path, db::RunLease{id, {}});
    if (summary_.interrupted || (exited && code == kExitInterrupted)) {
      // Stopped on request: the worker left the run resumable (pending, or 'running' with a
      // dead owner if it was killed), and it resumes next time.
      return;
    }
    auto r = db_.GetRun(id);
    const bool own_row = r && r->host == HostName() && r->pid == static_cast<int64_t>(worker.pid);
    if (r && r->status == db::RunStatus::kDone) {
      // Finished: by this worker before it died, or by the process that took the run over.
      ++(own_row ? summary_.completed : summary_.already_done);
      return;
    }
    if (r && r->status == db::RunStatus::kRunning && r->attempts > worker.attempts_at_start &&
        !own_row) {
      // Another process claimed the run since this worker started (after it stalled past the
      // heartbeat limit, say): it is that process's now, and marking it failed would end a run
      // that goes on. It waits for that owner as a busy run does. A row left running by an
      // owner that died before this worker started is not a new claim: that worker failed.
      queue_.emplace_back(id, Clock::now() + std::chrono::seconds(2));
      return;
    }
    ++summary_.failed;
    std::string reason;
    if (r && (r->status == db::RunStatus::kFailed || db::WasInterrupted(*r))) {
      // Failed by the worker itself, or interrupted by a write that failed (a full disk): the
      // worker left the row saying so, resumable; it is not marked failed over it.
      reason = r->error;
    } else {
      reason = exited ? fmt::format("worker exited with code {}", code)
                      : fmt::format("worker killed by signal {}", status.signal);
      (void)db_.FinishRun(id, db::RunStatus::kFailed, reason);
    }
    summary_.failures.push_back(fmt::format("{}: {}", Describe(db_, id), reason));
    if (!options_.progress_bar) {
      fmt::print(stderr, "[{}/{}] {} FAILED: {}\n", Finished(), total_, Describe(db_, id), reason);
    }
  }

  db::Database& db_;
  const PoolOptions& options_;
  const std::string exe_;
  const int total_;
  PoolSummary summary_;
  Progress progress_;
  std::deque<std::pair<int64_t, Clock::time_point>> queue_;
  std::map<pid_t, std::pair<Worker, Child>> active_;  ///< by pid: what it runs, and the worker
};

}  // namespace

Result<PoolSummary> RunPool(const std::vector<int64_t>& run_ids, const PoolOptions& options) {
  auto db = db::Database::Open(options.db_path);
  EH_TRY(db);
  // Ctrl-C stops the workers and returns with `interrupted` set (Pool::StopAll).
  const StopSignalScope stop(/*second_ends=*/false);
  Pool pool(*db, run_ids, options);
  return pool.Run();
}

}  // namespace eh::harness
