// Child processes with RAII: one place that forks and execs (only async-signal-safe calls in
// between), puts the child in its own process group when asked, wires its descriptors, waits with
// deadlines, and kills and reaps, so no caller leaves a zombie or an orphan behind.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"

namespace eh {

/// An owned file descriptor, closed on destruction.
class UniqueFd {
 public:
  UniqueFd() = default;
  /// Takes ownership of `fd` (-1 for none).
  explicit UniqueFd(int fd) : fd_(fd) {}
  /// Takes over `o`'s descriptor, leaving `o` empty.
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.release()) {}
  /// Closes ours, then takes over `o`'s descriptor.
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() { reset(); }

  /// The descriptor, or -1.
  int get() const { return fd_; }
  /// Gives up ownership without closing.
  int release();
  /// Closes the descriptor now.
  void reset();

 private:
  int fd_ = -1;
};

/// Where the child's stdin comes from.
enum class ChildInput {
  kInherit,  ///< the parent's stdin
  kNull,     ///< /dev/null, so a child that reads stdin never waits on the user's terminal
};

/// Where the child's stdout or stderr goes.
enum class ChildOutput {
  kInherit,   ///< the parent's descriptor
  kCapture,   ///< an unlinked temporary file the parent reads back (no pipe to drain, no cleanup)
  kToStdout,  ///< (stderr only) the same place as stdout, so one file keeps both in order
};

/// Which signal dispositions the child starts with.
enum class ChildSignals {
  kInherit,      ///< the parent's (ignored signals stay ignored across exec)
  kStopDefault,  ///< SIGINT and SIGTERM default, so a stop reaches children of a parent that
                 ///< catches or ignores them
  kAllDefault,   ///< every signal default and none blocked, whatever the parent ignores or blocks
};

/// What to start and how.
struct ChildSpec {
  /// The program and its arguments; argv[0] is the program (a path, or a name with search_path).
  std::vector<std::string> argv;
  /// Look argv[0] up on $PATH like execvp, for programs such as sbatch that live anywhere.
  bool search_path = false;
  /// The child's working directory; empty keeps the parent's.
  std::string cwd;
  /// Variables dropped from the inherited environment (names, no '='), so the child never sees a
  /// stale or private value.
  std::vector<std::string> env_remove;
  /// "K=V" entries appended to the inherited environment (after env_remove is applied).
  std::vector<std::string> env_add;
  /// Its own process group (pgid = pid), so Kill reaches whatever a shell or wrapper started.
  bool own_process_group = false;
  /// SIGKILL the child when the parent dies (PR_SET_PDEATHSIG), so `kill -9` of the parent leaves
  /// no orphan working on.
  bool die_with_parent = false;
  /// The child's signal dispositions.
  ChildSignals signals = ChildSignals::kInherit;
  /// The child's stdin.
  ChildInput stdin_from = ChildInput::kInherit;
  /// The child's stdout.
  ChildOutput stdout_to = ChildOutput::kInherit;
  /// The child's stderr.
  ChildOutput stderr_to = ChildOutput::kInherit;
  /// With stdout_to kCapture: capture into this file (created 0644 or appended to; a symbolic
  /// link at it is refused) instead of an unlinked temporary one, so what the child wrote stays
  /// for the user to read. Stdout() reads back only what this child wrote.
  std::string capture_path;
  /// When >= 3: a private Unix stream socket pair whose child end sits on this descriptor, so the
  /// two processes talk without a listening socket anyone else could reach.
  int socket_fd = -1;
  /// SO_SNDBUF/SO_RCVBUF of both socket ends (0: the system's), so a large message goes in one
  /// write.
  int socket_buffer_bytes = 0;
};

/// How a child ended.
struct ExitStatus {
  int code = 0;    ///< its exit code, when it exited
  int signal = 0;  ///< the signal that killed it; 0 when it exited
  /// Whether it exited by itself (rather than being killed by a signal).
  bool exited() const { return signal == 0; }
  /// The code a shell reports: the exit code, or 128 + the signal.
  int ShellCode() const { return signal != 0 ? 128 + signal : code; }
};

/// A finished child's exit code and what it wrote.
struct Completed {
  int exit_code = -1;      ///< ExitStatus::ShellCode(), or -1 when it timed out
  bool timed_out = false;  ///< it ran past its deadline and was killed
  std::string out;         ///< its captured stdout ("" unless kCapture)
  std::string err;         ///< its captured stderr ("" unless kCapture)
};

/// A started child process; destroying it kills what is left of it (its group) and reaps it.
class Child {
 public:
  /// Takes over `o`'s child, leaving `o` empty (pid -1, nothing to kill).
  Child(Child&& o) noexcept;
  /// Kills and reaps ours, then takes over `o`'s child.
  Child& operator=(Child&& o) noexcept;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Kills the child (its whole group, leftovers included) and reaps it, so none outlives us.
  ~Child();

  /// The child's process id (also its process group id with own_process_group); -1 if moved from.
  pid_t pid() const { return pid_; }

  /// The parent's end of the socket pair (-1 without one), in blocking mode.
  int socket() const { return socket_.get(); }
  /// Hands over the parent's end of the socket pair, for a caller that closes it on its own
  /// schedule (closing it is how the child learns the parent is done).
  UniqueFd TakeSocket() { return std::move(socket_); }

  /// The last `max_bytes` of what the child has written to its captured stdout so far.
  std::string Stdout(size_t max_bytes = std::string::npos) const;
  /// The last `max_bytes` of what the child has written to its captured stderr so far.
  std::string Stderr(size_t max_bytes = std::string::npos) const;

  /// Bounds the captured output files: one that has grown past `max_bytes` keeps only its last
  /// `keep_bytes`, after a line saying how many bytes were cut, so a chatty child cannot fill
  /// the temporary folder (the files are unlinked: nothing else would ever free them). Lines the
  /// child writes while it is cut may be lost with the rest. Returns the bytes cut.
  int64_t TrimCapturedOutput(size_t max_bytes, size_t keep_bytes);

  /// Bytes now held in the captured stdout and stderr files together.
  int64_t CapturedBytes() const;

  /// Waits until `deadline` for the child to end, reaping it; nullopt while it still runs. Once
  /// reaped, returns the same status every time.
  std::optional<ExitStatus> WaitFor(std::chrono::steady_clock::time_point deadline);
  /// WaitFor without waiting: the status if the child has ended (reaping it), else nullopt.
  std::optional<ExitStatus> Poll();

  /// Sends `sig` to the child's process group (and the child itself, should it have left the
  /// group) or, without its own group, to the child; after reaping, only a group is signalled
  /// (whatever the child left behind in it).
  void Kill(int sig);

  /// Blocks until the child has ended and reaps it; with its own group, also reaps every child of
  /// ours left in the group (a subreaper's adopted grandchildren), so call Kill first unless they
  /// are known to be ending.
  ExitStatus Reap();

  /// Waits until `deadline`; past it kills and reaps the child (timed_out, exit_code -1). Returns
  /// the captured output either way.
  Completed Finish(std::chrono::steady_clock::time_point deadline);

 private:
  friend Result<Child> Spawn(const ChildSpec& spec);
  Child() = default;
  void Release();

  pid_t pid_ = -1;
  bool own_group_ = false;
  std::optional<ExitStatus> status_;
  UniqueFd socket_;
  UniqueFd stdout_;
  UniqueFd stderr_;
  off_t stdout_base_ = 0;  ///< bytes the capture_path file held before this child
};

/// Starts `spec` and returns once the program runs (exec succeeded). Setting up (temporary files,
/// socket pair, fork) fails as kInternal ("socketpair: <reason>"); a program that cannot be
/// started fails as kNotFound (ENOENT) or kUnavailable, the message the system's reason alone
/// ("chdir '<dir>': <reason>" when the directory was the problem), so each caller words it in its
/// own terms ("cannot run 'sbatch': ...").
Result<Child> Spawn(const ChildSpec& spec);

/// Starts `spec` and waits up to `timeout` for it to finish (Child::Finish), for short commands
/// whose output is wanted whole.
Result<Completed> RunToCompletion(const ChildSpec& spec, std::chrono::milliseconds timeout);

}  // namespace eh
