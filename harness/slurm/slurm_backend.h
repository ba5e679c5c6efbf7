// `run --backend slurm`: writes the plan and a job script beside the shards, works out which
// runs are not done yet (in the database or any shard), submits those as one job array, and
// follows the array until it ends.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/status.h"
#include "harness/run/run_config.h"
#include "harness/slurm/slurm.h"

namespace eh::harness {

/// Where `run` executes its runs: worker processes on this machine, or one Slurm job array.
enum class Backend { kLocal, kSlurm };

/// The names `run --backend` takes.
inline constexpr auto kBackendNames =
    MakeEnumNames<Backend>("backend", {{Backend::kLocal, "local"}, {Backend::kSlurm, "slurm"}});

/// How to submit.
struct SlurmSubmission {
  std::string db_path;    ///< the merged database: its done runs are not resubmitted
  std::string shard_dir;  ///< plan, script, logs/ and the shards (made absolute)
  std::string slurm_args;
  int array_max = 0;  ///< 0: no limit
  bool wait = false;
  bool progress_bar = false;
  std::string job_name = "evalharness";
  double stale_after_s = 30;  ///< a shard's running run with a fresher heartbeat is not resubmitted
  ExecuteOptions execute;     ///< the array tasks' checkpoint settings
};

/// What SubmitPlan did.
struct SubmitOutcome {
  slurm::JobRecord record;        ///< job_id empty when nothing needed submitting
  int64_t already_done = 0;       ///< plan runs done in the database or a shard
  int64_t running_elsewhere = 0;  ///< plan runs a live task is writing (fresh heartbeat)
};

/// Writes the plan (`plan-<hash>.json`, so one plan is one file) and the job script, and submits
/// the runs of `runs` that are neither done nor running as one array (indices = plan indices).
/// A run's shard that is corrupt is renamed aside (`.corrupt-<time>`) so its task starts afresh.
/// `note` gets one line per thing worth saying (skipped shards, runs left out).
Result<SubmitOutcome> SubmitPlan(const std::vector<RunConfig>& runs, const std::string& plan_text,
                                 const SlurmSubmission& options,
                                 const std::function<void(const std::string&)>& note);

/// How a followed array ended.
struct FollowSummary {
  int64_t done = 0;
  int64_t failed = 0;
  std::vector<std::string> failures;  ///< "run 3 (random dmc/cartpole-swingup seed 1): reason"
};

/// Polls squeue and the array's shards every `poll_s` (plus 1 s per 100 tasks) until no task of
/// the array is pending or running, drawing a progress bar (terminal) or a line per change.
Result<FollowSummary> FollowArray(const slurm::JobRecord& record,
                                  const std::vector<RunConfig>& runs, bool progress_bar,
                                  double poll_s = 2.0, double stale_after_s = 30);

/// The whole `run --backend slurm`: submit, print the job id on stdout, follow with --wait.
/// Returns the exit code.
int RunOnSlurm(const std::vector<RunConfig>& runs, const std::string& plan_text,
               const SlurmSubmission& options);

}  // namespace eh::harness
