#include "suites/mujoco/error_trap.h"

#include <mujoco/mujoco.h>

#include <atomic>
#include <cstring>
#include <mutex>

namespace eh::suites::mujoco {
namespace {

// Fixed-size per-thread buffers: the handlers run inside MuJoCo's C frames, so they must neither
// allocate (std::bad_alloc would unwind through C) nor touch shared state (environments run one
// per thread). Longer messages are truncated.
constexpr size_t kMessageCapacity = 1024;
thread_local char t_error[kMessageCapacity] = {};
thread_local bool t_has_error = false;
thread_local char t_warning[kMessageCapacity] = {};
thread_local bool t_has_warning = false;

// Every message on every thread; a relaxed atomic increment neither allocates nor blocks.
std::atomic<uint64_t> g_message_count{0};

void CopyMessage(const char* msg, char* dst) noexcept {
  if (msg == nullptr) msg = "(null)";
  std::strncpy(dst, msg, kMessageCapacity - 1);
  dst[kMessageCapacity - 1] = '\0';
}

// noexcept: nothing may escape into MuJoCo's C frames.
void RecordError(const char* msg) noexcept {
  CopyMessage(msg, t_error);
  t_has_error = true;
  g_message_count.fetch_add(1, std::memory_order_relaxed);
}

void RecordWarning(const char* msg) noexcept {
  CopyMessage(msg, t_warning);
  t_has_warning = true;
  g_message_count.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

void InstallErrorTrap() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = RecordError;
    mju_user_warning = RecordWarning;
  });
}

void ClearTrappedMessages() {
  t_has_error = false;
  t_has_warning = false;
}

std::optional<std::string> TrappedError() {
  if (!t_has_error) return std::nullopt;
  return std::string(t_error);
}

std::optional<std::string> TrappedWarning() {
  if (!t_has_warning) return std::nullopt;
  return std::string(t_warning);
}

uint64_t TrappedMessageCount() { return g_message_count.load(std::memory_order_relaxed); }

ErrorScope::ErrorScope() {
  InstallErrorTrap();
  ClearTrappedMessages();
}

Status ErrorScope::Check(ErrorCode code, const std::string& what) const {
  if (auto error = TrappedError()) return Fail(code, what + ": " + *error);
  return {};
}

}  // namespace eh::suites::mujoco
