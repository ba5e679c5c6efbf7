// Errors as values at module boundaries: every fallible cross-module call returns Result<T>.
#pragma once

#include <string>
#include <tl/expected.hpp>
#include <utility>

namespace eh {

/// What kind of failure an Error reports; the CLI maps each to a documented exit code.
enum class ErrorCode {
  kInvalidArgument,  ///< bad user input (unknown name, malformed file or flag value)
  kNotFound,         ///< a named thing (run, file) does not exist
  kUnavailable,      ///< known but not runnable here (task not implemented, pipeline unsupported)
  kBusy,             ///< another process owns the resource (run claimed elsewhere)
  kDatabase,         ///< SQLite failed
  kSimulation,       ///< MuJoCo rejected a model or the simulation diverged
  kRender,           ///< the offscreen GL context failed
  kAgent,            ///< the agent failed (bad action, internal error)
  kScheduler,        ///< the cluster scheduler (Slurm) is missing or refused a request
  kWrite,            ///< a file could not be written (full disk, read-only or missing folder)
  kInternal,         ///< a bug in evalharness
};

/// A failure: its kind plus a message meant for the user.
struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

/// A value or the reason there is none.
template <class T>
using Result = tl::expected<T, Error>;

/// Success or the reason for failure.
using Status = tl::expected<void, Error>;

/// Builds the error side of a Result in one expression: `return Fail(ErrorCode::kX, "...")`.
inline tl::unexpected<Error> Fail(ErrorCode code, std::string message) {
  return tl::unexpected<Error>(Error{code, std::move(message)});
}

/// Propagation, in the manner of ccache's TRY: `EH_TRY(expr);` evaluates `expr` (a Status or a
/// Result) and, if it failed, returns its error from the enclosing function (which returns a
/// Status or a Result of any type).
#define EH_TRY(expr)                                                \
  do {                                                              \
    auto&& eh_try_result_ = (expr);                                 \
    if (!eh_try_result_) {                                          \
      return ::tl::unexpected<::eh::Error>(eh_try_result_.error()); \
    }                                                               \
  } while (false)

/// `EH_ASSIGN_OR_RETURN(auto x, expr);` declares `x` from the value of the Result `expr` (or
/// assigns an existing `x`), or returns its error from the enclosing function.
#define EH_ASSIGN_OR_RETURN(lhs, expr) \
  EH_ASSIGN_OR_RETURN_IMPL_(EH_STATUS_CONCAT_(eh_assign_result_, __LINE__), lhs, expr)
#define EH_STATUS_CONCAT_INNER_(a, b) a##b
#define EH_STATUS_CONCAT_(a, b) EH_STATUS_CONCAT_INNER_(a, b)
#define EH_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr)                           \
  auto tmp = (expr); /* NOLINT(bugprone-macro-parentheses): a name */       \
  if (!(tmp)) return ::tl::unexpected<::eh::Error>(std::move(tmp).error()); \
  lhs = std::move(*tmp)  // NOLINT(bugprone-macro-parentheses): a name; lhs may declare

/// Returns a copy of `e` with `context` prefixed, for adding where-it-happened on the way up.
Error WithContext(Error e, const std::string& context);

/// Short stable name of an error code ("invalid-argument", ...), used in stored error texts.
const char* ErrorCodeName(ErrorCode code);

}  // namespace eh
