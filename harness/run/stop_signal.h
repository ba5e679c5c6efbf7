// SIGINT and SIGTERM as a request to stop cleanly: what `run` does on Ctrl-C and what a
// `run-cell` worker does when Slurm preempts its job or the worker pool stops it.
#pragma once

#include <signal.h>

#include <atomic>

namespace eh::harness {

/// While alive, SIGINT and SIGTERM set signal() instead of ending the process; the previous
/// handlers come back when it is destroyed. With `second_ends` a second signal ends the
/// process as the default action would (a worker stuck in a long episode can still be killed);
/// one within 2 s of the first counts as the same request (Ctrl-C reaches a worker, then its
/// pool's SIGTERM).
/// The signal's number is the only process-wide state besides MuJoCo's error trap.
class StopSignalScope {
 public:
  explicit StopSignalScope(bool second_ends = true);
  ~StopSignalScope();
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;

  /// The signal received since the scope began (0: none).
  static const std::atomic<int>& signal();

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

}  // namespace eh::harness
