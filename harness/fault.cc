#include "harness/fault.h"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>

namespace eh::harness {

FaultPlan FaultPlan::Parse(const std::string& text) {
  FaultPlan plan;
  const auto colon = text.find(':');
  if (colon == std::string::npos) return plan;
  const std::string name = text.substr(0, colon);
  char* end = nullptr;
  const long long at = std::strtoll(text.c_str() + colon + 1, &end, 10);
  if (end == nullptr || *end != '\0' || at < 1) return plan;
  if (name == "checkpoint-write") {
    plan.point_ = FaultPoint::kCheckpointWrite;
  } else if (name == "eval-step") {
    plan.point_ = FaultPoint::kEvalStep;
  } else {
    return plan;
  }
  plan.armed_ = true;
  plan.at_ = at;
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

void FaultPlan::Kill() {
  ::kill(::getpid(), SIGKILL);
  for (;;) ::pause();  // SIGKILL cannot be caught: never reached
}

}  // namespace eh::harness
