// The Slurm backend: job scripts whose every user-supplied string is one quoted argument, the
// sbatch command line, job-array index lists, and reading squeue's view of an array. Slurm is
// driven through its own commands (sbatch, squeue), never through a shell.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/status.h"
#include "harness/run/execute_options.h"
#include "harness/run/run_config.h"
#include "results_db/merge.h"

namespace eh::harness::slurm {

/// `s` as one POSIX shell word in single quotes: nothing inside is expanded or split, newlines
/// included.
std::string ShellQuote(const std::string& s);

/// Splits a `--slurm-args` string into words as a shell would split them, without expanding
/// anything: whitespace separates, single and double quotes group, a backslash escapes the next
/// character (inside double quotes only before `"`, `\`, `$` and a backquote). `$`, backquotes
/// and globs are kept as they are. An unclosed quote is kInvalidArgument.
Result<std::vector<std::string>> SplitArgs(const std::string& text);

/// A `--array` value for these plan indices: ascending ranges ("0-3,5,7-9"), plus "%N" when
/// `max_running` > 0. Indices must be non-negative; duplicates are dropped.
std::string ArraySpec(std::vector<int64_t> indices, int max_running);

/// The plan indices an `--array` value names ("1,3-5:2%4" style; steps and "%N" allowed).
Result<std::vector<int64_t>> ParseArraySpec(const std::string& spec);

/// What one array task executes: `binary run-cell --plan PLAN --index $SLURM_ARRAY_TASK_ID
/// --shard-dir DIR --stale-after 0 --quiet` and the checkpoint settings.
struct JobScriptSpec {
  std::string binary;      ///< absolute path of evalharness as the nodes see it
  std::string plan_path;   ///< absolute path of the plan file
  std::string shard_dir;   ///< absolute path of the folder of shard databases
  ExecuteOptions execute;  ///< its checkpoint settings, passed to run-cell
};

/// The sh job script. User strings appear only as single-quoted arguments of one `exec` line,
/// never in comments or `#SBATCH` lines, so no name or path can end a line or run a command.
std::string JobScript(const JobScriptSpec& spec);

/// What to submit.
struct SubmitRequest {
  std::string script_path;
  std::string array;           ///< ArraySpec output
  std::string job_name;        ///< e.g. "evalharness-C8"
  std::string output_pattern;  ///< log file per task; "%A_%a" is expanded by Slurm
  int cpus_per_task = 1;
  std::vector<std::string> user_args;  ///< from --slurm-args, after ours so they can override
};

/// A path for sbatch's --output with '%' doubled, so Slurm reads it literally.
std::string EscapeFilenamePattern(const std::string& path);

/// Seconds before a job's time limit that Slurm is asked to send SIGTERM (`--signal`).
inline constexpr int kStopWarningSeconds = 120;

/// sbatch's argument vector (argv[0] = "sbatch"): --parsable, the array, name, log pattern,
/// CPUs per task, the user's arguments, then the script.
std::vector<std::string> SbatchArgv(const SubmitRequest& request);

/// The job id from `sbatch --parsable` output ("1234" or "1234;cluster").
Result<std::string> ParseSbatchOutput(const std::string& out);

/// Where an array task stands according to Slurm.
enum class TaskPhase {
  kPending,  ///< waiting to start (pending, requeued, held, suspended)
  kRunning,  ///< started and not ended
  kEnded,    ///< completed, failed, timed out, cancelled, preempted, node failure, ...
};

/// The phase of a Slurm job state name (RUNNING, PENDING, COMPLETED, TIMEOUT, ...); names this
/// build does not know count as running, so a task is never given up on by mistake.
TaskPhase PhaseOf(const std::string& state);

/// One array task as squeue lists it.
struct TaskState {
  int64_t index = 0;
  std::string state;  ///< Slurm's state name
  TaskPhase phase = TaskPhase::kPending;
};

/// Parses `squeue --noheader --array --states=all --format=%F|%K|%T` output, keeping the lines
/// of array job `job_id`. A task id may be a range ("[5-9%2]") when Slurm groups pending tasks.
/// A malformed line is kScheduler.
Result<std::map<int64_t, TaskState>> ParseSqueue(const std::string& out, const std::string& job_id);

/// A finished program's exit status and output.
struct ProgramOutput {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// Runs `argv` (found on $PATH, no shell) with stdin from /dev/null, capturing its output;
/// killed after `timeout_s`. A program that cannot be started is kScheduler naming it.
Result<ProgramOutput> RunProgram(const std::vector<std::string>& argv, double timeout_s);

/// Submits with sbatch and returns the job id; sbatch's own message on refusal.
Result<std::string> Submit(const SubmitRequest& request);

/// The tasks of array job `job_id` that Slurm still knows about (squeue); empty once Slurm has
/// forgotten the job (after MinJobAge), which callers read as "every task ended".
Result<std::map<int64_t, TaskState>> QueryArray(const std::string& job_id);

/// What a submission recorded beside its shards, so `status --slurm JOBID` can find the plan.
struct JobRecord {
  std::string job_id;
  std::string plan_path;
  std::string shard_dir;
  std::vector<int64_t> indices;  ///< plan indices submitted
  std::string log_dir;           ///< where the tasks' logs go (TaskLogPath)
  double submitted_at = 0;
};

/// Writes `DIR/job-<id>.json` (through a temporary file and a rename).
Status WriteJobRecord(const JobRecord& record);

/// Reads the record of job `job_id` from `shard_dir`; kNotFound says which file was looked for.
Result<JobRecord> ReadJobRecord(const std::string& shard_dir, const std::string& job_id);

/// The shard database of one run: `DIR/run-<settings hash>-s<seed>.db`, named by the run's
/// natural key so the same run always goes to the same file, whatever its plan index.
std::string ShardPath(const std::string& shard_dir, const RunConfig& config);

/// sbatch's --output pattern for logs in `log_dir`: "task-%A_%a.out" there, `log_dir` escaped.
std::string LogPattern(const std::string& log_dir);

/// The log file Slurm writes for task `index` of job `job_id` under LogPattern(log_dir).
std::string TaskLogPath(const std::string& log_dir, const std::string& job_id, int64_t index);

/// The runs of a plan file (`run --dry-run --format json`), in plan order.
Result<std::vector<RunConfig>> LoadPlanFile(const std::string& path);

/// The natural key of a planned run, as the database will store it.
db::RunKey KeyOfConfig(const RunConfig& config);

/// Where one planned run stands (a run, not a category × suite cell).
enum class RunStanding { kDone, kRunning, kFailed, kPending };

/// The text forms of run states, as `status` prints them.
inline constexpr auto kRunStandingNames =
    MakeEnumNames<RunStanding>("run state",
                               {{RunStanding::kDone, "done"},
                                {RunStanding::kRunning, "running"},
                                {RunStanding::kFailed, "failed"},
                                {RunStanding::kPending, "pending"}},
                               "pending");

/// Text form of a run state ("done", "running", "failed", "pending").
const char* ToString(RunStanding s);

/// One planned run's state and why.
struct ClassifiedRun {
  int64_t index = 0;
  RunStanding state = RunStanding::kPending;
  std::string detail;  ///< where it is done, the failure, Slurm's state, "interrupted", ...
};

/// The state of one stored run (null: not stored anywhere) from its row alone: a running row
/// whose heartbeat is older than `stale_after_s` at `now`, or whose owner on this host is dead,
/// is pending (interrupted; a rerun resumes it).
ClassifiedRun ClassifyStoredRun(const db::SightedRun* stored, double now, double stale_after_s);

/// Classifies plan entries `indices` from the stored runs (`states`, see db::CollectSightedRuns)
/// and, when `tasks` is given, Slurm's view of the array they were submitted as. A done copy
/// anywhere is done. With Slurm: a pending or running task is that; an ended task (or one Slurm
/// forgot) whose run is not done failed. Without: a running row whose heartbeat is older than
/// `stale_after_s` at `now` is pending (interrupted; a rerun resumes it).
std::vector<ClassifiedRun> ClassifyRuns(const std::vector<RunConfig>& plan,
                                        const std::vector<int64_t>& indices,
                                        const std::map<db::RunKey, db::SightedRun>& states,
                                        const std::map<int64_t, TaskState>* tasks, double now,
                                        double stale_after_s);

}  // namespace eh::harness::slurm
