// Runs planned runs in worker processes (one `evalharness run-cell` child per run), so a crash
// in one run cannot take the others down, and shows progress.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "harness/run/execute_options.h"

namespace eh::harness {

/// How the pool should behave.
struct PoolOptions {
  std::string db_path;
  int workers = 1;
  bool progress_bar = false;  ///< a redrawn bar with ETA (terminal) instead of plain lines
  /// Without the bar: seconds between plain progress lines (0 = none), so a batch log shows
  /// that the command is alive and how far it is.
  double progress_every_s = 30;
  double stale_after_s = 30;
  ExecuteOptions execute;  ///< passed on to every run-cell child (its checkpoint settings)
};

/// What happened to the runs.
struct PoolSummary {
  int completed = 0;
  int already_done = 0;
  int failed = 0;
  bool interrupted = false;
  std::vector<std::string> failures;  ///< "run 3 (random dmc/cartpole-swingup seed 2): reason"
};

/// Executes the runs with at most `workers` children at a time. A run owned by another live
/// process is retried until that process finishes it or dies. SIGINT/SIGTERM stop the children
/// and return with `interrupted` set; rerunning resumes.
Result<PoolSummary> RunPool(const std::vector<int64_t>& run_ids, const PoolOptions& options);

}  // namespace eh::harness
