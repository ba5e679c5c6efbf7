// What every bench shares: the malloc settings `evalharness` runs with, and the process's CPU time,
// which the update benches report beside wall time (on a shared machine it is the figure that
// other users' load does not inflate).
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "agents/precision.h"
#include "common/allocator.h"

namespace eh::bench {

/// CPU time this process has used, in milliseconds (all its threads).
inline double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) / 1e6;
}

/// Wall and CPU time of one timed call, in milliseconds: medians (and the wall-time minimum).
struct CallTimes {
  double median_ms = 0;
  double min_ms = 0;
  double median_cpu_ms = 0;
};

/// Times `calls` calls of `call` after `warmup` untimed ones; each call's times are divided by
/// `per_call` (a call that makes two updates reports one update's cost).
template <class Call>
CallTimes TimeCalls(int warmup, int calls, Call&& call, double per_call = 1) {
  std::vector<double> ms, cpu_ms;
  for (int i = 0; i < warmup + calls; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = ProcessCpuMs();
    call();
    const double c1 = ProcessCpuMs();
    const auto t1 = std::chrono::steady_clock::now();
    if (i >= warmup) {
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count() / per_call);
      cpu_ms.push_back((c1 - c0) / per_call);
    }
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  return {ms[ms.size() / 2], ms.front(), cpu_ms[cpu_ms.size() / 2]};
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

/// The flags every update bench takes: --flavour, --threads, --batch, --updates (--pairs for the
/// sac bench), --warmup and --precision; the defaults are each bench's.
struct UpdateFlags {
  std::string flavour;
  int threads = 1;
  int batch = 1;
  int updates = 1;
  int warmup = 1;
  agents::Precision precision = agents::Precision::kFp32;
};

/// `flags`' flavour parsed with `names` (an EnumNames table), or nothing with the reason on stderr.
template <class Names>
auto ParseFlavour(const char* bench, const Names& names, const UpdateFlags& flags)
    -> std::optional<std::decay_t<decltype(*names.Find(""))>> {
  auto parsed = names.Parse(flags.flavour);
  if (!parsed) {
    fmt::print(stderr, "{}: {}\n", bench, parsed.error().message);
    return std::nullopt;
  }
  return *parsed;
}

/// Reads `--key value` pairs into `f`, passing keys it does not know to `extra(key, value)`
/// (false: unknown too); `updates_flag` names the count flag. False for an odd count, an unknown
/// flag, an unusable precision or a count below 1, the reason for the last two on stderr.
template <class Extra>
bool ParseUpdateFlags(const char* bench, int argc, char** argv, const std::string& updates_flag,
                      UpdateFlags* f, Extra&& extra) {
  if ((argc - 1) % 2 != 0) return false;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const std::string v = argv[i + 1];
    if (k == "--flavour") {
      f->flavour = v;
    } else if (k == "--threads") {
      f->threads = std::atoi(v.c_str());
    } else if (k == "--batch") {
      f->batch = std::atoi(v.c_str());
    } else if (k == updates_flag) {
      f->updates = std::atoi(v.c_str());
    } else if (k == "--warmup") {
      f->warmup = std::atoi(v.c_str());
    } else if (k == "--precision") {
      if (!ParsePrecision(bench, v, &f->precision)) return false;
    } else if (!extra(k, v)) {
      return false;
    }
  }
  return f->threads >= 1 && f->batch >= 1 && f->updates >= 1;
}

}  // namespace eh::bench
