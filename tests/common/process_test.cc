// The child-process helper against real, short-lived children: exit statuses, captured output,
// deadlines that kill a whole group, the private socket pair, start failures, no zombies.
#include "common/process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace eh {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

ChildSpec Shell(const std::string& command) {
  ChildSpec spec;
  spec.argv = {"/bin/sh", "-c", command};
  spec.stdin_from = ChildInput::kNull;
  spec.stdout_to = ChildOutput::kCapture;
  spec.stderr_to = ChildOutput::kCapture;
  return spec;
}

// Whether `pid` is a live (not zombie) process.
bool Alive(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(f, line)) return false;
  const auto paren = line.rfind(')');
  return paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] != 'Z' &&
         line[paren + 2] != 'X';
}

TEST(Process, ExitStatusComesBack) {
  auto child = Spawn(Shell("exit 3"));
  ASSERT_TRUE(child) << child.error().message;
  const auto st = child->WaitFor(Clock::now() + std::chrono::seconds(10));
  ASSERT_TRUE(st);
  EXPECT_TRUE(st->exited());
  EXPECT_EQ(st->code, 3);
  EXPECT_EQ(st->ShellCode(), 3);
  // Once reaped, the same status every time.
  EXPECT_EQ(child->Poll()->code, 3);
}

TEST(Process, SignalIsReported) {
  auto child = Spawn(Shell("kill -TERM $$"));
  ASSERT_TRUE(child) << child.error().message;
  const ExitStatus st = child->Reap();
  EXPECT_FALSE(st.exited());
  EXPECT_EQ(st.signal, SIGTERM);
  EXPECT_EQ(st.ShellCode(), 128 + SIGTERM);
}

TEST(Process, OutputIsCapturedSeparatelyOrTogether) {
  auto r = RunToCompletion(Shell("echo out; echo err >&2; exit 4"), milliseconds(10000));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->exit_code, 4);
  EXPECT_FALSE(r->timed_out);
  EXPECT_EQ(r->out, "out\n");
  EXPECT_EQ(r->err, "err\n");

  ChildSpec both = Shell("echo one; echo two >&2; echo three");
  both.stderr_to = ChildOutput::kToStdout;
  auto child = Spawn(both);
  ASSERT_TRUE(child) << child.error().message;
  child->Reap();
  EXPECT_EQ(child->Stdout(), "one\ntwo\nthree\n");
  EXPECT_EQ(child->Stdout(6), "three\n");
  EXPECT_EQ(child->Stderr(), "");
}

TEST(Process, WorkingDirectoryAndEnvironment) {
  setenv("EH_PROCESS_TEST_DROPPED", "x", 1);
  ChildSpec spec = Shell("pwd; echo \"${EH_PROCESS_TEST_DROPPED:-gone} $EH_PROCESS_TEST_ADDED\"");
  spec.cwd = "/";
  spec.env_remove = {"EH_PROCESS_TEST_DROPPED"};
  spec.env_add = {"EH_PROCESS_TEST_ADDED=here"};
  auto r = RunToCompletion(spec, milliseconds(10000));
  unsetenv("EH_PROCESS_TEST_DROPPED");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->out, "/\ngone here\n");
}

TEST(Process, DeadlineKillsTheWholeGroupWithinIt) {
  // The shell starts a grandchild that would outlive a kill of the shell alone.
  ChildSpec spec = Shell("sleep 30 & echo $!; sleep 30");
  spec.own_process_group = true;
  auto child = Spawn(spec);
  ASSERT_TRUE(child) << child.error().message;
  EXPECT_EQ(getpgid(child->pid()), child->pid());
  // The grandchild's pid, once the shell has printed it.
  pid_t grandchild = 0;
  for (int i = 0; i < 500 && grandchild == 0; ++i) {
    std::istringstream(child->Stdout()) >> grandchild;
    if (grandchild == 0) std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_GT(grandchild, 0);
  EXPECT_TRUE(Alive(grandchild));
  const auto start = Clock::now();
  const Completed c = child->Finish(start + milliseconds(300));
  const auto took = Clock::now() - start;
  EXPECT_TRUE(c.timed_out);
  EXPECT_EQ(c.exit_code, -1);
  EXPECT_LT(took, milliseconds(2000));
  EXPECT_GE(took, milliseconds(300));
  // The grandchild got the group's SIGKILL; it is gone once init reaps it.
  for (int i = 0; i < 200 && Alive(grandchild); ++i) std::this_thread::sleep_for(milliseconds(5));
  EXPECT_FALSE(Alive(grandchild));
  EXPECT_EQ(kill(child->pid(), 0), -1);  // the shell itself is reaped
}

TEST(Process, SocketPairReachesTheChildOnItsDescriptor) {
  // The child reads one line from fd 3 and writes it back upper-cased.
  ChildSpec spec = Shell("read line <&3; echo \"$line\" | tr a-z A-Z >&3");
  spec.socket_fd = 3;
  spec.socket_buffer_bytes = 1 << 20;
  auto child = Spawn(spec);
  ASSERT_TRUE(child) << child.error().message;
  ASSERT_GE(child->socket(), 0);
  const std::string msg = "hello\n";
  ASSERT_EQ(write(child->socket(), msg.data(), msg.size()), static_cast<ssize_t>(msg.size()));
  std::string got;
  char buf[64];
  for (ssize_t n; (n = read(child->socket(), buf, sizeof(buf))) > 0;) {
    got.append(buf, static_cast<size_t>(n));
  }
  EXPECT_EQ(got, "HELLO\n");
  EXPECT_EQ(child->Reap().code, 0);
  // The parent's end can be handed over; the child object no longer owns it.
  UniqueFd taken = child->TakeSocket();
  EXPECT_GE(taken.get(), 0);
  EXPECT_EQ(child->socket(), -1);
}

TEST(Process, MissingProgramIsAnErrorValue) {
  ChildSpec spec;
  spec.argv = {"evalharness-no-such-program"};
  spec.search_path = true;
  auto child = Spawn(spec);
  ASSERT_FALSE(child);
  EXPECT_EQ(child.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(child.error().message, std::strerror(ENOENT));

  spec.argv = {"/nonexistent/evalharness-no-such-program"};
  spec.search_path = false;
  auto r = RunToCompletion(spec, milliseconds(1000));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);

  ChildSpec in_missing_dir = Shell("true");
  in_missing_dir.cwd = "/nonexistent-evalharness-dir";
  auto d = Spawn(in_missing_dir);
  ASSERT_FALSE(d);
  EXPECT_EQ(d.error().code, ErrorCode::kNotFound);
  EXPECT_NE(d.error().message.find("chdir '/nonexistent-evalharness-dir'"), std::string::npos);
}

TEST(Process, CapturedOutputIsCutBackToItsTailWhileTheChildGoesOn) {
  // A chatty child: 20 MB on stderr, then it keeps writing after the parent has cut the file.
  auto child =
      Spawn(Shell("head -c 20000000 /dev/zero | tr '\\0' x >&2; echo first-end >&2; "
                  "sleep 0.3; echo after-the-cut >&2"));
  ASSERT_TRUE(child) << child.error().message;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (child->CapturedBytes() < 20000000 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // "first-end" written
  const int64_t cut = child->TrimCapturedOutput(1 << 20, 4096);
  EXPECT_GT(cut, 19000000);
  EXPECT_LT(child->CapturedBytes(), 8192);
  EXPECT_EQ(child->TrimCapturedOutput(1 << 20, 4096), 0);  // below the bound: left alone
  child->WaitFor(deadline);
  const std::string err = child->Stderr();
  EXPECT_EQ(err.rfind("[evalharness: ", 0), 0u) << err.substr(0, 80);
  EXPECT_NE(err.find("earlier bytes of output cut]"), std::string::npos);
  EXPECT_NE(err.find("first-end\n"), std::string::npos);
  // The child's later writes land after the kept tail (O_APPEND), not past a hole.
  EXPECT_NE(err.find("first-end\nafter-the-cut\n"), std::string::npos);
  EXPECT_LT(err.size(), 8192u);
}

TEST(Process, PathSearchFindsPrograms) {
  ChildSpec spec;
  spec.argv = {"sh", "-c", "echo found"};
  spec.search_path = true;
  spec.stdout_to = ChildOutput::kCapture;
  auto r = RunToCompletion(spec, milliseconds(10000));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->out, "found\n");
}

TEST(Process, DestructorLeavesNoZombie) {
  pid_t running = -1;
  pid_t exited = -1;
  {
    ChildSpec spec = Shell("sleep 30");
    spec.own_process_group = true;
    auto child = Spawn(spec);
    ASSERT_TRUE(child) << child.error().message;
    running = child->pid();
    auto quick = Spawn(Shell("exit 0"));
    ASSERT_TRUE(quick) << quick.error().message;
    exited = quick->pid();
    std::this_thread::sleep_for(milliseconds(50));  // `quick` is a zombie until reaped
  }
  int status = 0;
  errno = 0;
  EXPECT_EQ(waitpid(running, &status, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD);
  errno = 0;
  EXPECT_EQ(waitpid(exited, &status, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD);
}

TEST(Process, MovedChildKeepsOwnership) {
  auto child = Spawn(Shell("exit 5"));
  ASSERT_TRUE(child) << child.error().message;
  Child moved = std::move(*child);
  EXPECT_EQ(child->pid(), -1);
  EXPECT_EQ(moved.Reap().code, 5);
}

}  // namespace
}  // namespace eh
