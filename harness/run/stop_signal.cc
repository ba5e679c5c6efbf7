#include "harness/run/stop_signal.h"

#include <time.h>

#include <cstdint>

namespace eh::harness {
namespace {

std::atomic<int> g_stop_signal{0};
std::atomic<int64_t> g_first_ns{0};  // when the first signal came (CLOCK_MONOTONIC)
std::atomic<bool> g_second_ends{true};

// A second signal this soon after the first is the same request arriving twice (Ctrl-C reaches
// a worker directly, then its pool's SIGTERM), not a user insisting.
constexpr int64_t kSameRequestNs = 2'000'000'000;

int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // async-signal-safe
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void OnStopSignal(int sig) {
  if (g_stop_signal.load() == 0) {
    g_first_ns.store(NowNs());
    g_stop_signal.store(sig);
    return;
  }
  if (g_second_ends.load() && NowNs() - g_first_ns.load() > kSameRequestNs) {
    ::signal(sig, SIG_DFL);  // the default action: the process ends as it would have
    ::raise(sig);
  }
}

}  // namespace

StopSignalScope::StopSignalScope(bool second_ends) {
  g_stop_signal.store(0);
  g_second_ends.store(second_ends);
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
}

StopSignalScope::~StopSignalScope() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
}

const std::atomic<int>& StopSignalScope::signal() { return g_stop_signal; }

}  // namespace eh::harness
