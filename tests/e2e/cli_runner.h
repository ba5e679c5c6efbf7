// Runs the evalharness binary as a child process with captured output and a hard timeout, so a
// hanging command fails its test instead of blocking CI.
#pragma once

#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/process.h"

namespace e2e {

/// What a finished (or timed-out) command did.
struct CommandResult {
  int exit_code = -1;      ///< exit status; 128 + signal if killed by a signal; -1 on timeout
  bool timed_out = false;  ///< the command ran past its timeout and was killed
  std::string out;         ///< everything written to stdout
  std::string err;         ///< everything written to stderr
};

/// Makes this process adopt orphaned descendants, so killed workers are reaped by the test.
inline void BecomeSubreaper() {
  static const bool done = [] { return prctl(PR_SET_CHILD_SUBREAPER, 1) == 0; }();
  (void)done;
}

/// The command `binary args...` in directory `cwd`, in its own process group, stdin from
/// /dev/null and stdout and stderr captured. The environment is the test's, less the variables
/// that would point the command at the user's own files ($EVALHARNESS_DB, $EVALHARNESS_AGENTS,
/// $EVALHARNESS_TASKS, $EVALHARNESS_TORCH_MODULE), and with $XDG_CONFIG_HOME set to
/// `cwd`/.config, so agents and tasks registered in the developer's ~/.config never leak into a
/// test.
inline eh::ChildSpec CommandSpec(const std::string& binary, const std::vector<std::string>& args,
                                 const std::string& cwd) {
  eh::ChildSpec spec;
  spec.argv = {binary};
  spec.argv.insert(spec.argv.end(), args.begin(), args.end());
  spec.cwd = cwd;
  spec.env_remove = {"EVALHARNESS_DB", "EVALHARNESS_AGENTS", "EVALHARNESS_TASKS",
                     "EVALHARNESS_TORCH_MODULE", "XDG_CONFIG_HOME"};
  spec.env_add = {"XDG_CONFIG_HOME=" + cwd + "/.config"};
  spec.own_process_group = true;
  spec.stdin_from = eh::ChildInput::kNull;
  spec.stdout_to = eh::ChildOutput::kCapture;
  spec.stderr_to = eh::ChildOutput::kCapture;
  return spec;
}

/// What a command that could not be started did: exit code 127 (126 for a missing directory),
/// as a shell reports it, or -1 when no process was made; the reason on stderr.
inline CommandResult NotStarted(const eh::Error& e) {
  CommandResult r;
  if (e.code == eh::ErrorCode::kInternal) {
    r.exit_code = -1;
  } else {
    r.exit_code = e.message.rfind("chdir", 0) == 0 ? 126 : 127;
  }
  r.err = e.message;
  return r;
}

/// A started command in its own process group (CommandSpec), its output captured.
class Child {
 public:
  /// Starts `binary args...` in directory `cwd` (see CommandSpec).
  Child(const std::string& binary, const std::vector<std::string>& args, const std::string& cwd) {
    BecomeSubreaper();
    auto child = eh::Spawn(CommandSpec(binary, args, cwd));
    if (child) {
      child_.emplace(std::move(*child));
    } else {
      not_started_ = NotStarted(child.error());
    }
  }

  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// The child's pid, which is also its process group id; -1 if it could not be started.
  pid_t pid() const { return child_ ? child_->pid() : -1; }

  /// Whether the child has exited (reaping it if so); false while it runs.
  bool Exited() { return !child_ || child_->Poll().has_value(); }

  /// Waits up to `timeout` for the child to exit; past it, kills its process group.
  CommandResult Wait(std::chrono::milliseconds timeout) {
    if (!child_) return not_started_;
    const eh::Completed c = child_->Finish(std::chrono::steady_clock::now() + timeout);
    CommandResult r;
    r.exit_code = c.exit_code;
    r.timed_out = c.timed_out;
    r.out = c.out;
    r.err = c.err;
    return r;
  }

  /// Sends SIGKILL to the whole process group (the command and its workers) and reaps them all.
  void KillGroup() {
    if (!child_) return;
    child_->Kill(SIGKILL);
    child_->Reap();
  }

 private:
  std::optional<eh::Child> child_;  ///< empty when it could not be started
  CommandResult not_started_;
};

/// Runs a command to completion (or timeout) and returns its exit code and output; `env` adds
/// "NAME=value" variables to CommandSpec's environment.
inline CommandResult RunCommand(const std::string& binary, const std::vector<std::string>& args,
                                const std::string& cwd, std::chrono::milliseconds timeout,
                                const std::vector<std::string>& env = {}) {
  BecomeSubreaper();
  eh::ChildSpec spec = CommandSpec(binary, args, cwd);
  spec.env_add.insert(spec.env_add.end(), env.begin(), env.end());
  auto c = eh::RunToCompletion(spec, timeout);
  if (!c) return NotStarted(c.error());
  CommandResult r;
  r.exit_code = c->exit_code;
  r.timed_out = c->timed_out;
  r.out = std::move(c->out);
  r.err = std::move(c->err);
  return r;
}

}  // namespace e2e
