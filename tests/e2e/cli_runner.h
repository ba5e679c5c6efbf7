// Runs the evalharness binary as a child process with captured output and a hard timeout, so a
// hanging command fails its test instead of blocking CI.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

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

/// Returns an unlinked temporary file's descriptor (output capture that needs no cleanup).
inline int AnonymousTempFile() {
  const char* base = std::getenv("TMPDIR");
  std::string tmpl = std::string(base && *base ? base : "/tmp") + "/evalharness-e2e-out-XXXXXX";
  const int fd = mkstemp(tmpl.data());
  if (fd >= 0) unlink(tmpl.c_str());
  return fd;
}

/// Reads a whole file descriptor from offset 0.
inline std::string ReadAll(int fd) {
  std::string s;
  char buf[65536];
  off_t off = 0;
  for (;;) {
    const ssize_t n = pread(fd, buf, sizeof(buf), off);
    if (n <= 0) break;
    s.append(buf, static_cast<size_t>(n));
    off += n;
  }
  return s;
}

/// A started command in its own process group, its stdout and stderr going to temp files.
class Child {
 public:
  /// Starts `binary args...` in directory `cwd`. The environment is the test's, less the
  /// variables that would point the command at the user's own files ($EVALHARNESS_DB,
  /// $EVALHARNESS_AGENTS, $EVALHARNESS_TASKS, $EVALHARNESS_TORCH_MODULE), and with $XDG_CONFIG_HOME
  /// set to `cwd`/.config, so agents and tasks registered in the developer's ~/.config never leak
  /// into a test.
  Child(const std::string& binary, const std::vector<std::string>& args, const std::string& cwd) {
    BecomeSubreaper();
    out_fd_ = AnonymousTempFile();
    err_fd_ = AnonymousTempFile();
    // Everything the child needs is prepared before fork: after it, only async-signal-safe calls.
    std::vector<std::string> argv_s = {binary};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::string config_home = "XDG_CONFIG_HOME=" + cwd + "/.config";
    std::vector<char*> envp;
    for (char** e = environ; e && *e; ++e) {
      if (std::strncmp(*e, "EVALHARNESS_DB=", 15) == 0 ||
          std::strncmp(*e, "EVALHARNESS_AGENTS=", 19) == 0 ||
          std::strncmp(*e, "EVALHARNESS_TASKS=", 18) == 0 ||
          std::strncmp(*e, "EVALHARNESS_TORCH_MODULE=", 25) == 0 ||
          std::strncmp(*e, "XDG_CONFIG_HOME=", 16) == 0) {
        continue;
      }
      envp.push_back(*e);
    }
    envp.push_back(config_home.data());
    envp.push_back(nullptr);
    const int null_fd = open("/dev/null", O_RDONLY | O_CLOEXEC);
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      if (chdir(cwd.c_str()) != 0) _exit(126);
      dup2(null_fd, STDIN_FILENO);
      dup2(out_fd_, STDOUT_FILENO);
      dup2(err_fd_, STDERR_FILENO);
      execve(binary.c_str(), argv.data(), envp.data());
      _exit(127);
    }
    if (pid_ > 0) setpgid(pid_, pid_);  // also here, so the group exists before we return
    if (null_fd >= 0) close(null_fd);
  }

  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// Kills whatever is left of the command, so no test leaves processes behind.
  ~Child() {
    if (pid_ > 0 && !reaped_) KillGroup();
    if (out_fd_ >= 0) close(out_fd_);
    if (err_fd_ >= 0) close(err_fd_);
  }

  /// The child's pid, which is also its process group id.
  pid_t pid() const { return pid_; }

  /// Whether the child has exited (reaping it if so); false while it runs.
  bool Exited() {
    if (reaped_ || pid_ <= 0) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) Reaped(status);
    return reaped_;
  }

  /// Waits up to `timeout` for the child to exit; past it, kills its process group.
  CommandResult Wait(std::chrono::milliseconds timeout) {
    CommandResult r;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!Exited()) {
      if (std::chrono::steady_clock::now() > deadline) {
        KillGroup();
        r.timed_out = true;
        status_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    r.exit_code = pid_ > 0 ? status_ : -1;
    r.out = ReadAll(out_fd_);
    r.err = ReadAll(err_fd_);
    return r;
  }

  /// Sends SIGKILL to the whole process group (the command and its workers) and reaps them all.
  void KillGroup() {
    if (pid_ <= 0) return;
    kill(-pid_, SIGKILL);
    int status = 0;
    for (;;) {
      const pid_t p = waitpid(-pid_, &status, 0);
      if (p == pid_) Reaped(status);
      if (p < 0 && errno != EINTR) break;  // ECHILD: nothing of the group is left
    }
    reaped_ = true;
  }

 private:
  /// Records the exit status of the main child.
  void Reaped(int status) {
    reaped_ = true;
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  pid_t pid_ = -1;
  int out_fd_ = -1;
  int err_fd_ = -1;
  bool reaped_ = false;
  int status_ = -1;
};

/// Runs a command to completion (or timeout) and returns its exit code and output.
inline CommandResult RunCommand(const std::string& binary, const std::vector<std::string>& args,
                                const std::string& cwd, std::chrono::milliseconds timeout) {
  Child child(binary, args, cwd);
  return child.Wait(timeout);
}

}  // namespace e2e
