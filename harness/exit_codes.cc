#include "harness/exit_codes.h"

#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <string>

namespace eh::harness {

int ExitCodeFor(const Error& e) {
  switch (e.code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kNotFound:
      return kExitUsage;
    case ErrorCode::kUnavailable:
      return kExitUnavailable;
    case ErrorCode::kBusy:
      return kExitBusy;
    case ErrorCode::kDatabase:
      return kExitDatabase;
    case ErrorCode::kSimulation:
    case ErrorCode::kRender:
    case ErrorCode::kAgent:
      return kExitRunsFailed;
    case ErrorCode::kScheduler:
      return kExitScheduler;
    case ErrorCode::kWrite:
      return kExitWrite;
    case ErrorCode::kInternal:
      return kExitInternal;
  }
  return kExitInternal;
}

int ReportError(const Error& e) {
  fmt::print(stderr, "evalharness: error: {}\n", e.message);
  return ExitCodeFor(e);
}

int RunGuarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    return ReportError(
        Error{ErrorCode::kInternal, std::string("unexpected exception: ") + e.what()});
  } catch (...) {
    return ReportError(Error{ErrorCode::kInternal, "unexpected non-standard exception"});
  }
}

}  // namespace eh::harness
