// The process exit codes of every evalharness command; documented in README.md.
#pragma once

#include <functional>

#include "common/status.h"

namespace eh::harness {

/// Exit codes. Each one means one thing, so scripts and schedulers can act on it.
enum ExitCode : int {
  kExitOk = 0,             ///< everything asked for was done
  kExitRunsFailed = 1,     ///< the command worked but at least one run failed (see `report`)
  kExitUsage = 2,          ///< bad command line or input file (unknown name, malformed JSON)
  kExitUnavailable = 3,    ///< nothing runnable: the selection's tasks cannot run in this build
  kExitDatabase = 4,       ///< the results database could not be opened, read or written
  kExitBusy = 5,           ///< run-cell: the run is owned by another live process
  kExitScheduler = 6,      ///< the cluster scheduler (sbatch, squeue) is missing or refused
  kExitWrite = 7,          ///< an output file could not be written (full disk, read-only folder)
  kExitInternal = 70,      ///< a bug in evalharness
  kExitInterrupted = 130,  ///< stopped by SIGINT/SIGTERM; rerun the same command to resume
};

/// The exit code for a failure of this kind.
int ExitCodeFor(const Error& e);

/// Prints "evalharness: error: <message>" to stderr and returns ExitCodeFor(e).
int ReportError(const Error& e);

/// Runs a command's body: its exit code, or, if an exception escapes it (a bug), the exception's
/// message reported as an internal error and kExitInternal, never std::terminate's abort.
int RunGuarded(const std::function<int()>& body);

}  // namespace eh::harness
