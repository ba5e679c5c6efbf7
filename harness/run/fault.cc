#include "harness/run/fault.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace eh::harness {

FaultPlan FaultPlan::Parse(const std::string& text) {
  FaultPlan plan;
  const auto colon = text.find(':');
  if (colon == std::string::npos) return plan;
  const std::string name = text.substr(0, colon);
  char* end = nullptr;
  const long long at = std::strtoll(text.c_str() + colon + 1, &end, 10);
  if (end == nullptr || at < 1) return plan;
  int err = 0;
  if (*end == ':') {
    const std::string kind(end + 1);
    if (kind == "ENOSPC") {
      err = ENOSPC;
    } else if (kind == "EIO") {
      err = EIO;
    } else {
      return plan;
    }
  } else if (*end != '\0') {
    return plan;
  }
  const auto point = kFaultPointNames.Find(name);
  if (!point) return plan;
  plan.point_ = *point;
  plan.armed_ = true;
  plan.at_ = at;
  plan.errno_ = err;
  return plan;
}

FaultPlan FaultPlan::FromEnvironment() {
  const char* text = std::getenv("EVALHARNESS_FAULT");
  return Parse(text ? text : "");
}

bool FaultPlan::Hit(FaultPoint point) {
  if (!armed_ || point != point_) return false;
  return ++hits_ == at_;
}

int FaultPlan::WriteFault(FaultPoint point) {
  if (!Hit(point)) return 0;
  if (errno_ == 0) Kill();
  return errno_;
}

std::string FaultPlan::Injected(int err) {
  return std::string(std::strerror(err)) + " (injected by EVALHARNESS_FAULT)";
}

void FaultPlan::Kill() {
  ::kill(::getpid(), SIGKILL);
  for (;;) ::pause();  // SIGKILL cannot be caught: never reached
}

}  // namespace eh::harness
