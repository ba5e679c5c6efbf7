// glibc malloc settings for a process that trains libtorch agents.
//
// Why: a training update allocates and frees tensors of a few MiB thousands of times. With glibc's
// defaults each such block is either mmap'd and unmapped on every free or trimmed off the heap top,
// so every update faults its pages in again: pixel `der` on Breakout spent 3/4 of its CPU time in
// page faults (136 s for 1 000 updates, 37 s with the settings below). Keeping freed memory in the
// heap costs resident memory up to the peak, which a training run reaches anyway.
#pragma once

#include <functional>
#include <optional>
#include <string>

namespace eh::harness {

/// What TuneAllocator did.
enum class AllocatorTuning {
  kApplied,     ///< the settings below are in force
  kUserChoice,  ///< the user set glibc malloc options in the environment; left as they are
  kUnsupported  ///< not glibc malloc (another libc, or a sanitizer's allocator)
};

/// Threshold above which a block gets its own mapping (blocks below it come from the heap).
inline constexpr int kMmapThresholdBytes = 256 << 20;
/// Free memory at the heap top kept before glibc returns it to the system.
inline constexpr int kTrimThresholdBytes = 1 << 30;
/// Extra heap requested each time the heap grows.
inline constexpr int kTopPadBytes = 64 << 20;

/// Looks an environment variable up; returns nullopt when it is unset.
using EnvLookup = std::function<std::optional<std::string>(const std::string&)>;

/// True when the environment already carries glibc malloc options (MALLOC_*_ variables or a
/// glibc.malloc tunable), which the user's choice should win over.
bool UserSetMallocOptions(const EnvLookup& env);

/// Applies the settings above unless the user chose their own; call once, first thing in main.
AllocatorTuning TuneAllocator(const EnvLookup& env);

/// TuneAllocator over the process environment.
AllocatorTuning TuneAllocator();

}  // namespace eh::harness
