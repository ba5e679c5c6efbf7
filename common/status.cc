#include "common/status.h"

#include "common/enum_names.h"

namespace eh {
namespace {

// The names stored in runs' error texts: they are data, so they never change.
constexpr auto kErrorCodeNames =
    MakeEnumNames<ErrorCode>("error code",
                             {{ErrorCode::kInvalidArgument, "invalid-argument"},
                              {ErrorCode::kNotFound, "not-found"},
                              {ErrorCode::kUnavailable, "unavailable"},
                              {ErrorCode::kBusy, "busy"},
                              {ErrorCode::kDatabase, "database"},
                              {ErrorCode::kSimulation, "simulation"},
                              {ErrorCode::kRender, "render"},
                              {ErrorCode::kAgent, "agent"},
                              {ErrorCode::kScheduler, "scheduler"},
                              {ErrorCode::kWrite, "write"},
                              {ErrorCode::kInternal, "internal"}},
                             "internal");

}  // namespace

Error WithContext(Error e, const std::string& context) {
  e.message = context + ": " + e.message;
  return e;
}

const char* ErrorCodeName(ErrorCode code) { return kErrorCodeNames.ToString(code); }

}  // namespace eh
