#include "harness/pool.h"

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
#include "harness/stop_signal.h"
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

}  // namespace

Result<PoolSummary> RunPool(const std::vector<int64_t>& run_ids, const PoolOptions& options) {
  auto db = db::Database::Open(options.db_path);
  EH_TRY(db);
  const std::string exe = SelfExe();
  // Ctrl-C stops the workers (SIGTERM: each ends at an episode boundary, a learner after a
  // checkpoint) and returns with `interrupted` set; the pool keeps waiting for them.
  const StopSignalScope stop(/*second_ends=*/false);

  PoolSummary summary;
  Progress progress(*db, run_ids, options.progress_bar, options.progress_every_s);
  std::deque<std::pair<int64_t, Clock::time_point>> queue;
  for (int64_t id : run_ids) queue.emplace_back(id, Clock::now());
  std::map<pid_t, std::pair<int64_t, Child>> active;  // by pid: run id and its worker
  const int total = static_cast<int>(run_ids.size());
  auto finished = [&] { return summary.completed + summary.already_done + summary.failed; };
  auto last_draw = Clock::now() - std::chrono::seconds(1);

  // What a worker's end means for its run.
  auto on_worker_end = [&](int64_t id, const ExitStatus& status) {
    const bool exited = status.exited();
    const int code = exited ? status.code : -1;
    if (exited && code == kExitBusy) {
      queue.emplace_back(id, Clock::now() + std::chrono::seconds(2));
      return;
    }
    if (exited && code == kExitOk) {
      ++summary.completed;
      if (!options.progress_bar) {
        fmt::print(stderr, "[{}/{}] {} done\n", finished(), total, Describe(*db, id));
      }
      return;
    }
    // A worker that died (stopped, killed, crashed) may leave its last episodes in the run's
    // journal only: they are stored now, so `status` and `report` count them before a resume.
    // The file stays: only a run's owner removes it (another process may own the run now).
    (void)db::FoldJournal(*db, options.db_path, id);
    if (summary.interrupted || (exited && code == kExitInterrupted)) {
      // Stopped on request: the worker left the run resumable (pending, or 'running' with a
      // dead owner if it was killed), and it resumes next time.
      return;
    }
    ++summary.failed;
    std::string reason;
    auto r = db->GetRun(id);
    if (r && (r->status == db::RunStatus::kFailed || db::WasInterrupted(*r))) {
      // Failed by the worker itself, or interrupted by a write that failed (a full disk): the
      // worker left the row saying so, resumable; it is not marked failed over it.
      reason = r->error;
    } else {
      reason = exited ? fmt::format("worker exited with code {}", code)
                      : fmt::format("worker killed by signal {}", status.signal);
      (void)db->FinishRun(id, db::RunStatus::kFailed, reason);
    }
    summary.failures.push_back(fmt::format("{}: {}", Describe(*db, id), reason));
    if (!options.progress_bar) {
      fmt::print(stderr, "[{}/{}] {} FAILED: {}\n", finished(), total, Describe(*db, id), reason);
    }
  };

  while (!queue.empty() || !active.empty()) {
    if (StopSignalScope::signal().load() != 0 && !summary.interrupted) {
      summary.interrupted = true;
      queue.clear();
      for (auto& [pid, worker] : active) worker.second.Kill(SIGTERM);
    }
    // Start children up to the worker limit; runs waiting on another owner wait their turn.
    while (!summary.interrupted && static_cast<int>(active.size()) < options.workers &&
           !queue.empty() && queue.front().second <= Clock::now()) {
      const int64_t id = queue.front().first;
      queue.pop_front();
      if (auto r = db->GetRun(id); r && r->status == db::RunStatus::kDone) {
        ++summary.already_done;
        continue;
      }
      auto child = SpawnRun(exe, options.db_path, id, options.execute);
      if (!child && child.error().code == ErrorCode::kInternal) {
        return Fail(ErrorCode::kInternal, "fork failed");
      }
      if (!child) {
        // The program could not be started: what a worker that exits 127 before running means.
        on_worker_end(id, ExitStatus{127, 0});
        continue;
      }
      const pid_t pid = child->pid();
      active.emplace(pid, std::make_pair(id, std::move(*child)));
    }
    bool reaped = false;
    for (auto it = active.begin(); it != active.end(); ++it) {
      if (const auto status = it->second.second.Poll()) {
        const int64_t id = it->second.first;
        active.erase(it);
        on_worker_end(id, *status);
        reaped = true;
        break;
      }
    }
    if (reaped) continue;
    if (Clock::now() - last_draw > std::chrono::milliseconds(500)) {
      progress.Update(finished(), total);
      last_draw = Clock::now();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  progress.Update(finished(), total);
  progress.Finish();
  return summary;
}

}  // namespace eh::harness
