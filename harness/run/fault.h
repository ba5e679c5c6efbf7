// Fault injection for the crash and I/O-error tests: $EVALHARNESS_FAULT names a point in a run's
// execution at which the run-cell process kills itself with SIGKILL, so a test can stop a run
// exactly while a checkpoint is being written or an evaluation is in flight (a kill from
// outside cannot aim that well), or at which a write fails as a full or failing disk makes it
// fail (ENOSPC, EIO). Unset, it costs one comparison per point.
#pragma once

#include <cstdint>
#include <string>

#include "common/enum_names.h"

namespace eh::harness {

/// The places a FaultPlan can stop a run.
enum class FaultPoint {
  kCheckpointWrite,  ///< a checkpoint half written (its temporary file cut to half its size)
  kEvalStep,         ///< an environment step of an evaluation episode
  kJournalAppend,    ///< an episode appended to the run's journal
  kDatabaseStore,    ///< journaled episodes stored in the database
  kLossLogAppend,    ///< a training episode's losses appended to the run's loss log
  kReportWrite,      ///< `report --out`'s file written (half of it, then the error)
  kMergeStore,       ///< a shard's runs merged into the target database (in its transaction)
};

/// The points' names in $EVALHARNESS_FAULT.
inline constexpr auto kFaultPointNames =
    MakeEnumNames<FaultPoint>("fault point", {{FaultPoint::kCheckpointWrite, "checkpoint-write"},
                                              {FaultPoint::kEvalStep, "eval-step"},
                                              {FaultPoint::kJournalAppend, "journal-append"},
                                              {FaultPoint::kDatabaseStore, "db-store"},
                                              {FaultPoint::kLossLogAppend, "loss-log-append"},
                                              {FaultPoint::kReportWrite, "report-write"},
                                              {FaultPoint::kMergeStore, "merge-store"}});

/// Which point to stop at, and at which hit of it (counting from 1, in this process).
class FaultPlan {
 public:
  /// No fault.
  FaultPlan() = default;

  /// Parses "POINT:N" (a kill at the Nth hit) or "POINT:N:ENOSPC" / "POINT:N:EIO" (that write
  /// fails with that error instead), POINT one of checkpoint-write, eval-step, journal-append,
  /// db-store, loss-log-append, report-write, merge-store (an error at eval-step means
  /// nothing); anything else (or "") is no fault.
  static FaultPlan Parse(const std::string& text);

  /// The plan in $EVALHARNESS_FAULT.
  static FaultPlan FromEnvironment();

  /// Counts a hit of `point`; true when it is the planned one (the caller then calls Kill,
  /// after doing the damage the point stands for, or fails with error()).
  bool Hit(FaultPoint point);

  /// The errno the planned write fails with; 0 when the plan is a kill.
  int error() const { return errno_; }

  /// For a write site without damage of its own to do: counts a hit of `point` and, at the
  /// planned one, kills the process (a kill plan) or returns the errno the write fails with;
  /// 0 otherwise.
  int WriteFault(FaultPoint point);

  /// "<the error's text> (injected by EVALHARNESS_FAULT)", the reason an injected failure gives.
  static std::string Injected(int err);

  /// Kills this process with SIGKILL, as a crash or `kill -9` would.
  [[noreturn]] static void Kill();

 private:
  bool armed_ = false;
  FaultPoint point_ = FaultPoint::kEvalStep;
  int64_t at_ = 0;
  int64_t hits_ = 0;
  int errno_ = 0;
};

}  // namespace eh::harness
