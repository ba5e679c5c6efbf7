// How a run is executed, apart from what it is: settings that never change its results, so they
// are not part of its settings hash. Shared by the runner, the worker pool and the Slurm backend.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace eh::harness {

/// Training env steps between a learner's checkpoints, besides the ones after each evaluation
/// block: a pixel learner's checkpoint at 100k steps (its replay buffer, most of it) takes
/// about a second to write against minutes of training per 10k steps (docs/checkpoints.md).
inline constexpr int64_t kDefaultCheckpointEvery = 10000;

/// How ExecuteRun executes a run: settings that never change its results.
struct ExecuteOptions {
  /// Seconds without heartbeat after which another owner counts as dead.
  double stale_after_s = 30;
  /// Training env steps between checkpoints besides those after evaluations (0: only those).
  int64_t checkpoint_every = kDefaultCheckpointEvery;
  /// Keep the run's last checkpoint once it is done (its final learned state); else it is
  /// deleted with the run's checkpoint folder, as nothing resumes a done run.
  bool keep_checkpoints = false;
  /// Not a command-line setting: when non-null and non-zero (the signal a run-cell process was
  /// asked to stop with), the run stops at the next episode boundary, a learner after writing
  /// a checkpoint, and is left resumable (RunOutcome::kInterrupted).
  const std::atomic<int>* stop_signal = nullptr;
};

/// The `run-cell` arguments that carry `options`' checkpoint settings to a worker process (the
/// pool's children, Slurm's array tasks); the heartbeat setting each caller passes itself.
inline std::vector<std::string> CheckpointArgs(const ExecuteOptions& options) {
  std::vector<std::string> args = {"--checkpoint-every", std::to_string(options.checkpoint_every)};
  if (options.keep_checkpoints) args.emplace_back("--keep-checkpoints");
  return args;
}

}  // namespace eh::harness
