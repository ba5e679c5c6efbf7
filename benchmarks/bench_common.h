// What every bench shares: the malloc settings `evalharness` runs with, and the process's CPU time,
// which the update benches report beside wall time (on a shared machine it is the figure that
// other users' load does not inflate).
#pragma once

#include <fmt/format.h>

#include <ctime>
#include <string>

#include "agents/precision.h"
#include "common/allocator.h"

namespace eh::bench {

/// CPU time this process has used, in milliseconds (all its threads).
inline double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) / 1e6;
}

/// Applies evalharness's glibc malloc settings (common/allocator.h), as its main does, unless the
/// environment chose others, and names what is in force for the bench's output. Without them a
/// bench measures glibc's page faults, which depend on the process's allocation history, not the
/// update that a training run pays for.
inline const char* TuneAllocatorAsEvalharness() {
  return kAllocatorTuningNames.ToString(TuneAllocator(ProcessEnv()));
}

/// Reads a `--precision` value into `out`: false (with the reason on stderr, `bench` naming the
/// program) for an unknown name or a precision this host cannot run natively, as `run` refuses it.
inline bool ParsePrecision(const char* bench, const std::string& value, agents::Precision* out) {
  auto parsed = agents::kPrecisionNames.Parse(value);
  if (!parsed) {
    fmt::print(stderr, "{}: {}\n", bench, parsed.error().message);
    return false;
  }
  if (auto why = agents::PrecisionUnsupportedBecause(*parsed); !why.empty()) {
    fmt::print(stderr, "{}: {}\n", bench, why);
    return false;
  }
  *out = *parsed;
  return true;
}

}  // namespace eh::bench
