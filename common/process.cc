#include "common/process.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <thread>

// environ: declared by <unistd.h> (_GNU_SOURCE, which g++ and clang++ define for libstdc++).

namespace eh {
namespace {

using Clock = std::chrono::steady_clock;

std::string Errno(const char* what) { return fmt::format("{}: {}", what, std::strerror(errno)); }

ExitStatus Decode(int wait_status) {
  ExitStatus s;
  if (WIFSIGNALED(wait_status)) {
    s.signal = WTERMSIG(wait_status);
  } else {
    s.code = WEXITSTATUS(wait_status);
  }
  return s;
}

// `fd` moved to a number >= `min_fd`, so the child's dup2 onto its low targets (0-2 and the
// socket's number) never overwrites another source, and dup2 never meets its own source (which
// would keep close-on-exec set).
Result<UniqueFd> Above(UniqueFd fd, int min_fd) {
  if (fd.get() < 0 || fd.get() >= min_fd) return fd;
  UniqueFd moved(fcntl(fd.get(), F_DUPFD_CLOEXEC, min_fd));
  if (moved.get() < 0) return Fail(ErrorCode::kInternal, Errno("fcntl"));
  return moved;
}

// An unlinked temporary file: output the parent reads back, with nothing to drain or clean up.
Result<UniqueFd> CaptureFile(int min_fd) {
  const char* base = std::getenv("TMPDIR");
  std::string tmpl = std::string(base && *base ? base : "/tmp") + "/evalharness-child-XXXXXX";
  // O_APPEND: the child's writes always go to the end, so the parent may cut the file short
  // (TrimCapturedOutput) without leaving the child writing past a hole.
  UniqueFd fd(mkostemp(tmpl.data(), O_CLOEXEC | O_APPEND));
  if (fd.get() < 0) return Fail(ErrorCode::kInternal, Errno("mkostemp"));
  unlink(tmpl.c_str());
  return Above(std::move(fd), min_fd);
}

// Reads `fd` from offset `start` to its end, without moving the offset the child writes at.
std::string ReadFrom(int fd, off_t start) {
  std::string s;
  char buf[65536];
  for (off_t off = start;;) {
    const ssize_t n = pread(fd, buf, sizeof(buf), off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    s.append(buf, static_cast<size_t>(n));
    off += n;
  }
  return s;
}

std::string ReadTail(const UniqueFd& fd, size_t max_bytes, off_t base = 0) {
  if (fd.get() < 0) return "";
  struct stat st {};
  if (fstat(fd.get(), &st) != 0 || st.st_size <= base) return "";
  const auto size = static_cast<size_t>(st.st_size - base);
  std::string s =
      ReadFrom(fd.get(), base + (max_bytes < size ? static_cast<off_t>(size - max_bytes) : 0));
  if (s.size() > max_bytes) s.erase(0, s.size() - max_bytes);
  return s;
}

// The candidates execvp would try for `name`, computed before fork (getenv and allocation are
// not async-signal-safe).
std::vector<std::string> SearchPath(const std::string& name) {
  if (name.find('/') != std::string::npos) return {name};
  const char* path = std::getenv("PATH");
  const std::string dirs = path ? path : "/bin:/usr/bin";
  std::vector<std::string> out;
  size_t begin = 0;
  for (;;) {
    const size_t end = dirs.find(':', begin);
    const std::string dir = dirs.substr(begin, end == std::string::npos ? end : end - begin);
    out.push_back((dir.empty() ? std::string(".") : dir) + "/" + name);
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return out;
}

// What the child reports through the exec pipe when it cannot start the program.
struct StartFailure {
  int step;  // kChdirStep or kExecStep
  int err;
};
constexpr int kChdirStep = 1;
constexpr int kExecStep = 2;

// In the child between fork and exec: async-signal-safe calls only.
[[noreturn]] void ReportAndExit(int pipe_fd, int step, int err) {
  const StartFailure f{step, err};
  ssize_t n;
  do {
    n = write(pipe_fd, &f, sizeof(f));
  } while (n < 0 && errno == EINTR);
  _exit(127);
}

}  // namespace

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = o.release();
  }
  return *this;
}

int UniqueFd::release() {
  const int fd = fd_;
  fd_ = -1;
  return fd;
}

void UniqueFd::reset() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

Child::Child(Child&& o) noexcept
    : pid_(o.pid_),
      own_group_(o.own_group_),
      status_(o.status_),
      socket_(std::move(o.socket_)),
      stdout_(std::move(o.stdout_)),
      stderr_(std::move(o.stderr_)),
      stdout_base_(o.stdout_base_) {
  o.pid_ = -1;
}

Child& Child::operator=(Child&& o) noexcept {
  if (this != &o) {
    Release();
    pid_ = o.pid_;
    own_group_ = o.own_group_;
    status_ = o.status_;
    socket_ = std::move(o.socket_);
    stdout_ = std::move(o.stdout_);
    stderr_ = std::move(o.stderr_);
    stdout_base_ = o.stdout_base_;
    o.pid_ = -1;
  }
  return *this;
}

Child::~Child() { Release(); }

void Child::Release() {
  if (pid_ <= 0) return;
  Kill(SIGKILL);
  Reap();
  pid_ = -1;
}

std::string Child::Stdout(size_t max_bytes) const {
  return ReadTail(stdout_, max_bytes, stdout_base_);
}

std::string Child::Stderr(size_t max_bytes) const { return ReadTail(stderr_, max_bytes); }

namespace {

// Bytes in `fd`'s file (0 without one).
int64_t FileBytes(const UniqueFd& fd) {
  struct stat st {};
  return fd.get() >= 0 && fstat(fd.get(), &st) == 0 ? static_cast<int64_t>(st.st_size) : 0;
}

// Cuts `fd`'s file to its last `keep` bytes behind a note; the bytes cut.
int64_t Trim(const UniqueFd& fd, size_t max_bytes, size_t keep) {
  const int64_t size = FileBytes(fd);
  if (size <= static_cast<int64_t>(max_bytes)) return 0;
  const std::string tail = ReadTail(fd, keep);
  const int64_t cut = size - static_cast<int64_t>(tail.size());
  if (ftruncate(fd.get(), 0) != 0) return 0;
  const std::string text =
      fmt::format("[evalharness: {} earlier bytes of output cut]\n", cut) + tail;
  // O_APPEND: this lands at the new end, which is 0.
  for (size_t done = 0; done < text.size();) {
    const ssize_t n = write(fd.get(), text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<size_t>(n);
  }
  return cut;
}

}  // namespace

int64_t Child::TrimCapturedOutput(size_t max_bytes, size_t keep_bytes) {
  const int64_t cut = Trim(stdout_, max_bytes, keep_bytes);
  if (cut > 0) stdout_base_ = 0;  // the earlier children's part went with the rest
  return cut + Trim(stderr_, max_bytes, keep_bytes);
}

int64_t Child::CapturedBytes() const { return FileBytes(stdout_) + FileBytes(stderr_); }

std::optional<ExitStatus> Child::WaitFor(Clock::time_point deadline) {
  if (status_ || pid_ <= 0) return status_;
  // Short sleeps first: most waits are for a child that is just ending.
  auto step = std::chrono::milliseconds(1);
  for (;;) {
    int st = 0;
    const pid_t r = waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = Decode(st);
      return status_;
    }
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      status_ = ExitStatus{};  // ECHILD: someone else reaped it; nothing left to wait for
      return status_;
    }
    const auto now = Clock::now();
    if (now >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::min<Clock::duration>(step, deadline - now));
    step = std::min(step * 2, std::chrono::milliseconds(5));
  }
}

std::optional<ExitStatus> Child::Poll() { return WaitFor(Clock::time_point::min()); }

void Child::Kill(int sig) {
  if (pid_ <= 0) return;
  if (own_group_) kill(-pid_, sig);
  if (!status_) kill(pid_, sig);
}

ExitStatus Child::Reap() {
  if (pid_ <= 0) return status_.value_or(ExitStatus{});
  if (own_group_) {
    // Every child of ours in the group: the child itself and, in a subreaper, the grandchildren
    // it left behind; ECHILD once none is left.
    for (;;) {
      int st = 0;
      const pid_t r = waitpid(-pid_, &st, 0);
      if (r == pid_) status_ = Decode(st);
      if (r < 0 && errno != EINTR) break;
    }
  }
  while (!status_) {
    int st = 0;
    const pid_t r = waitpid(pid_, &st, 0);
    if (r == pid_) {
      status_ = Decode(st);
    } else if (r < 0 && errno != EINTR) {
      status_ = ExitStatus{};  // ECHILD: someone else reaped it
    }
  }
  return *status_;
}

Completed Child::Finish(Clock::time_point deadline) {
  Completed c;
  if (const auto st = WaitFor(deadline)) {
    c.exit_code = st->ShellCode();
  } else {
    Kill(SIGKILL);
    Reap();
    c.timed_out = true;
  }
  c.out = Stdout();
  c.err = Stderr();
  return c;
}

namespace {

// The child's output file: the log at capture_path (appended to; `base` is how much it held
// before), or an unlinked capture file.
Result<UniqueFd> OpenStdout(const ChildSpec& spec, int min_fd, off_t* base) {
  if (spec.capture_path.empty()) return CaptureFile(min_fd);
  // O_APPEND as CaptureFile's; O_NOFOLLOW: a link planted at the log's name is not written
  // through.
  UniqueFd fd(
      open(spec.capture_path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644));
  if (fd.get() < 0) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot open {}: {}", spec.capture_path, std::strerror(errno)));
  }
  struct stat st {};
  *base = fstat(fd.get(), &st) == 0 ? st.st_size : 0;
  return Above(std::move(fd), min_fd);
}

// The two ends of the child's private socket: the parent's and the child's.
struct SocketPair {
  UniqueFd ours;
  UniqueFd theirs;
};

Result<SocketPair> OpenSocketPair(const ChildSpec& spec, int min_fd) {
  int sv[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
    return Fail(ErrorCode::kInternal, Errno("socketpair"));
  }
  SocketPair pair{UniqueFd(sv[0]), UniqueFd(sv[1])};
  if (spec.socket_buffer_bytes > 0) {
    for (const int fd : sv) {
      setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &spec.socket_buffer_bytes,
                 sizeof(spec.socket_buffer_bytes));
      setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &spec.socket_buffer_bytes,
                 sizeof(spec.socket_buffer_bytes));
    }
  }
  EH_ASSIGN_OR_RETURN(pair.theirs, Above(std::move(pair.theirs), min_fd));
  return pair;
}

// Everything exec needs, built before fork: after it, the child may make async-signal-safe
// calls only. Not copyable: argv and envp point into the strings.
struct ExecImage {
  explicit ExecImage(const ChildSpec& spec)
      : argv_s(spec.argv),
        programs(spec.search_path ? SearchPath(spec.argv[0])
                                  : std::vector<std::string>{spec.argv[0]}) {
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (char** e = environ; e && *e; ++e) {
      const bool removed =
          std::any_of(spec.env_remove.begin(), spec.env_remove.end(), [&](const std::string& name) {
            return std::strncmp(*e, name.c_str(), name.size()) == 0 && (*e)[name.size()] == '=';
          });
      if (!removed) env_s.emplace_back(*e);
    }
    env_s.insert(env_s.end(), spec.env_add.begin(), spec.env_add.end());
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
  }
  ExecImage(const ExecImage&) = delete;
  ExecImage& operator=(const ExecImage&) = delete;

  std::vector<std::string> argv_s;
  std::vector<std::string> programs;  ///< where to look for argv[0], in order
  std::vector<std::string> env_s;
  std::vector<char*> argv;
  std::vector<char*> envp;
};

// The descriptors the child's stdin, stdout, stderr and socket become (-1: left as they are).
struct ChildFds {
  int in = -1;
  int out = -1;
  int err = -1;
  int socket = -1;
};

// In the child between fork and exec: resets signals and the mask as the spec asks, joins its
// own group, moves the descriptors into place and execs, reporting a failed chdir or exec on
// `report_fd`. Async-signal-safe calls only.
[[noreturn]] void BecomeChild(const ChildSpec& spec, const ChildFds& fds, const ExecImage& image,
                              const sigset_t& parent_mask, int report_fd) {
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigset_t none;
  sigemptyset(&none);
  if (spec.signals == ChildSignals::kAllDefault) {
    for (int sig = 1; sig < NSIG; ++sig) sigaction(sig, &dfl, nullptr);
  } else if (spec.signals == ChildSignals::kStopDefault) {
    sigaction(SIGINT, &dfl, nullptr);
    sigaction(SIGTERM, &dfl, nullptr);
  }
  if (spec.own_process_group) setpgid(0, 0);
  if (spec.die_with_parent) prctl(PR_SET_PDEATHSIG, SIGKILL);
  sigprocmask(SIG_SETMASK, spec.signals == ChildSignals::kAllDefault ? &none : &parent_mask,
              nullptr);
  if (!spec.cwd.empty() && chdir(spec.cwd.c_str()) != 0) {
    ReportAndExit(report_fd, kChdirStep, errno);
  }
  if (fds.in >= 0) dup2(fds.in, STDIN_FILENO);
  if (fds.out >= 0) dup2(fds.out, STDOUT_FILENO);
  if (fds.err >= 0) dup2(fds.err, STDERR_FILENO);
  if (fds.socket >= 0) dup2(fds.socket, spec.socket_fd);
  // execvp's rule: a permission problem anywhere on the path beats "not found".
  int err = ENOENT;
  bool denied = false;
  for (const auto& program : image.programs) {
    execve(program.c_str(), image.argv.data(), image.envp.data());
    err = errno;
    if (err == EACCES) {
      denied = true;
    } else if (err != ENOENT && err != ENOTDIR && err != ESTALE && err != ENODEV &&
               err != ETIMEDOUT) {
      break;
    }
  }
  ReportAndExit(report_fd, kExecStep, denied && err != EACCES ? EACCES : err);
}

// Reads the child's start report: nothing (exec closed the pipe: the program runs) or its failed
// step, as the error Spawn returns.
Status StartOutcome(int report_fd, const ChildSpec& spec) {
  StartFailure failure{};
  ssize_t n;
  do {
    n = read(report_fd, &failure, sizeof(failure));
  } while (n < 0 && errno == EINTR);
  if (n != static_cast<ssize_t>(sizeof(failure))) return {};
  const ErrorCode code = failure.err == ENOENT ? ErrorCode::kNotFound : ErrorCode::kUnavailable;
  if (failure.step == kChdirStep) {
    return Fail(code, fmt::format("chdir '{}': {}", spec.cwd, std::strerror(failure.err)));
  }
  return Fail(code, std::strerror(failure.err));
}

}  // namespace

Result<Child> Spawn(const ChildSpec& spec) {
  if (spec.argv.empty()) return Fail(ErrorCode::kInternal, "Spawn without a program");
  if (spec.stdout_to == ChildOutput::kToStdout) {
    return Fail(ErrorCode::kInternal, "Spawn: stdout cannot go to stdout");
  }
  if (spec.socket_fd >= 0 && spec.socket_fd <= STDERR_FILENO) {
    return Fail(ErrorCode::kInternal, "Spawn: the socket cannot replace stdin, stdout or stderr");
  }
  const int min_fd = std::max(STDERR_FILENO + 1, spec.socket_fd + 1);
  Child child;
  child.own_group_ = spec.own_process_group;

  // Everything the child needs is prepared here: after fork, only async-signal-safe calls.
  UniqueFd null_in;
  if (spec.stdin_from == ChildInput::kNull) {
    UniqueFd fd(open("/dev/null", O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) return Fail(ErrorCode::kInternal, Errno("open /dev/null"));
    EH_ASSIGN_OR_RETURN(null_in, Above(std::move(fd), min_fd));
  }
  if (spec.stdout_to == ChildOutput::kCapture) {
    EH_ASSIGN_OR_RETURN(child.stdout_, OpenStdout(spec, min_fd, &child.stdout_base_));
  }
  if (spec.stderr_to == ChildOutput::kCapture) {
    EH_ASSIGN_OR_RETURN(child.stderr_, CaptureFile(min_fd));
  }
  UniqueFd theirs;
  if (spec.socket_fd >= 0) {
    EH_ASSIGN_OR_RETURN(SocketPair pair, OpenSocketPair(spec, min_fd));
    child.socket_ = std::move(pair.ours);
    theirs = std::move(pair.theirs);
  }
  ChildFds fds;
  fds.in = null_in.get();
  fds.out = child.stdout_.get();
  fds.err = spec.stderr_to == ChildOutput::kToStdout ? fds.out : child.stderr_.get();
  fds.socket = theirs.get();
  const ExecImage image(spec);

  // The child reports a failed chdir or exec through this pipe; exec closes it (close-on-exec),
  // which tells the parent the program runs.
  int p[2];
  if (pipe2(p, O_CLOEXEC) != 0) return Fail(ErrorCode::kInternal, Errno("pipe2"));
  UniqueFd report_r(p[0]);
  UniqueFd report_w_low(p[1]);
  EH_ASSIGN_OR_RETURN(UniqueFd report_w, Above(std::move(report_w_low), min_fd));

  // No signal handler of the parent may run in the child before exec: block everything across
  // fork, reset dispositions in the child, then restore (or clear) the mask.
  sigset_t all;
  sigfillset(&all);
  sigset_t old_mask;
  pthread_sigmask(SIG_SETMASK, &all, &old_mask);
  const pid_t pid = fork();
  if (pid == 0) BecomeChild(spec, fds, image, old_mask, report_w.get());
  const int fork_errno = errno;
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  if (pid < 0) return Fail(ErrorCode::kInternal, fmt::format("fork: {}", strerror(fork_errno)));
  child.pid_ = pid;
  // Also here, so the group exists before Spawn returns whatever the scheduler ran first (fails
  // harmlessly once the child has exec'ed).
  if (spec.own_process_group) setpgid(pid, pid);
  report_w.reset();
  if (auto started = StartOutcome(report_r.get(), spec); !started) {
    child.Reap();
    child.pid_ = -1;
    return tl::unexpected(started.error());
  }
  return child;
}

Result<Completed> RunToCompletion(const ChildSpec& spec, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  EH_ASSIGN_OR_RETURN(Child child, Spawn(spec));
  return child.Finish(deadline);
}

}  // namespace eh
