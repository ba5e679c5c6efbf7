// The process's CPU time, which the update benches report beside wall time: on a shared machine
// it is the figure that other users' load does not inflate.
#pragma once

#include <ctime>

namespace eh::bench {

/// CPU time this process has used, in milliseconds (all its threads).
inline double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) / 1e6;
}

}  // namespace eh::bench
