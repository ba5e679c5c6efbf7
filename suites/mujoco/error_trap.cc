#include "suites/mujoco/error_trap.h"

#include <mujoco/mujoco.h>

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

void CopyMessage(const char* msg, char* dst) noexcept {
  if (msg == nullptr) msg = "(null)";
  std::strncpy(dst, msg, kMessageCapacity - 1);
  dst[kMessageCapacity - 1] = '\0';
}

// noexcept: nothing may escape into MuJoCo's C frames.
void RecordError(const char* msg) noexcept {
  CopyMessage(msg, t_error);
  t_has_error = true;
}

void RecordWarning(const char* msg) noexcept {
  CopyMessage(msg, t_warning);
  t_has_warning = true;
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

ErrorScope::ErrorScope() {
  InstallErrorTrap();
  ClearTrappedMessages();
}

Status ErrorScope::Check(ErrorCode code, const std::string& what) const {
  if (auto error = TrappedError()) return Fail(code, what + ": " + *error);
  return {};
}

}  // namespace eh::suites::mujoco
