#include "common/status.h"

namespace eh {

Error WithContext(Error e, const std::string& context) {
  e.message = context + ": " + e.message;
  return e;
}

const char* ErrorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid-argument";
    case ErrorCode::kNotFound:
      return "not-found";
    case ErrorCode::kUnavailable:
      return "unavailable";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kDatabase:
      return "database";
    case ErrorCode::kSimulation:
      return "simulation";
    case ErrorCode::kRender:
      return "render";
    case ErrorCode::kAgent:
      return "agent";
    case ErrorCode::kScheduler:
      return "scheduler";
    case ErrorCode::kWrite:
      return "write";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "internal";
}

}  // namespace eh
