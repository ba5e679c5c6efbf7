// glibc malloc settings for a process that trains libtorch agents.
//
// Why: a training update allocates and frees tensors of a few MiB thousands of times. With glibc's
// defaults each such block is either mmap'd and unmapped on every free or trimmed off the heap top,
// so every update faults its pages in again: pixel `der` on Breakout took 3.7x the CPU time (136 s
// instead of 37 s for its warm-up and 1 000 updates), the difference mostly page faults. Keeping
// freed memory in the heap costs resident memory up to the peak, which a run reaches anyway.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "common/enum_names.h"

namespace eh {

/// What TuneAllocator did.
enum class AllocatorTuning {
  kApplied,     ///< the settings below are in force
  kUserChoice,  ///< glibc malloc options in the environment, or EVALHARNESS_MALLOC=glibc: left
  kUnsupported  ///< not glibc malloc (another libc, or a sanitizer's allocator)
};

/// AllocatorTuning's names, as the benches print them beside their timings.
inline constexpr auto kAllocatorTuningNames = MakeEnumNames<AllocatorTuning>(
    "allocator tuning", {{AllocatorTuning::kApplied, "tuned"},
                         {AllocatorTuning::kUserChoice, "environment"},
                         {AllocatorTuning::kUnsupported, "unsupported"}});

/// The variable that chooses: "tuned" (the default) or "glibc" (glibc's own defaults, e.g. to
/// measure what the settings buy).
inline constexpr const char* kMallocChoiceVariable = "EVALHARNESS_MALLOC";

/// Threshold above which a block gets its own mapping (blocks below it come from the heap).
inline constexpr int kMmapThresholdBytes = 256 << 20;
/// Free memory at the heap top kept before glibc returns it to the system.
inline constexpr int kTrimThresholdBytes = 1 << 30;
/// Extra heap requested each time the heap grows.
inline constexpr int kTopPadBytes = 64 << 20;

/// Looks an environment variable up; returns nullopt when it is unset.
using EnvLookup = std::function<std::optional<std::string>(const std::string&)>;

/// True when the environment already carries glibc malloc options (MALLOC_*_ variables or a
/// glibc.malloc tunable) or EVALHARNESS_MALLOC=glibc, which the user's choice should win over.
bool UserSetMallocOptions(const EnvLookup& env);

/// False when EVALHARNESS_MALLOC holds something other than "tuned" or "glibc" (a misspelling,
/// which counts as "tuned"; main warns about it).
bool MallocChoiceIsValid(const EnvLookup& env);

/// Applies the settings above unless the user chose otherwise; call once, first thing in main.
AllocatorTuning TuneAllocator(const EnvLookup& env);

/// The process environment, as an EnvLookup.
EnvLookup ProcessEnv();

}  // namespace eh
