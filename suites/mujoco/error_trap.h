// The one fenced piece of process-wide state in evalharness: MuJoCo's error/warning hooks.
//
// MuJoCo's default error handler prints, waits for Enter and exits the process, which would hang
// or kill a headless run. MuJoCo 2.2's mju_error calls mju_user_error and, if that returns, simply
// returns to its caller; throwing a C++ exception or longjmp-ing through MuJoCo's C frames is not
// safe. So the trap only records the message (into a fixed per-thread buffer, never allocating or
// throwing) and returns; callers prevent errors by validating inputs, and check the trap after the
// few calls that can still report one (context creation, data allocation).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/status.h"

namespace eh::suites::mujoco {

/// Installs the recording error and warning handlers once per process (thread-safe, idempotent).
void InstallErrorTrap();

/// Forgets this thread's recorded MuJoCo error and warning.
void ClearTrappedMessages();

/// The last MuJoCo error reported on this thread since the last clear, if any.
std::optional<std::string> TrappedError();

/// The last MuJoCo warning reported on this thread since the last clear, if any.
std::optional<std::string> TrappedWarning();

/// How many errors and warnings MuJoCo has reported in this process so far, on any thread (a
/// lock-free counter beside the per-thread messages), so a test harness can fail a test during
/// which MuJoCo complained even when the message went to a worker thread's buffer.
uint64_t TrappedMessageCount();

/// Scope around MuJoCo calls that may report an error: installs the trap, clears this thread's
/// messages on entry, and turns a recorded error into an Error of the caller's kind.
class ErrorScope {
 public:
  /// Installs the trap if needed and clears this thread's recorded messages.
  ErrorScope();

  /// OK if MuJoCo reported no error since construction; else `code` with "<what>: <message>".
  Status Check(ErrorCode code, const std::string& what) const;
};

}  // namespace eh::suites::mujoco
