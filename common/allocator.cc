#include "common/allocator.h"

#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace eh {

bool UserSetMallocOptions(const EnvLookup& env) {
  // The variables glibc itself reads at start-up (mallopt(3)); any one of them turns glibc's
  // dynamic threshold off, so mixing ours with a user's partial choice would give neither.
  for (const char* name : {"MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_",
                           "MALLOC_MMAP_MAX_"}) {
    if (env(name)) return true;
  }
  if (env(kMallocChoiceVariable) == std::optional<std::string>("glibc")) return true;
  const auto tunables = env("GLIBC_TUNABLES");
  return tunables && tunables->find("glibc.malloc.") != std::string::npos;
}

bool MallocChoiceIsValid(const EnvLookup& env) {
  const auto choice = env(kMallocChoiceVariable);
  return !choice || choice->empty() || *choice == "tuned" || *choice == "glibc";
}

AllocatorTuning TuneAllocator(const EnvLookup& env) {
  if (UserSetMallocOptions(env)) return AllocatorTuning::kUserChoice;
#if defined(__GLIBC__)
  // mallopt returns 0 when the allocator is not glibc's (sanitizers intercept it).
  if (mallopt(M_MMAP_THRESHOLD, kMmapThresholdBytes) != 1) return AllocatorTuning::kUnsupported;
  mallopt(M_TRIM_THRESHOLD, kTrimThresholdBytes);
  mallopt(M_TOP_PAD, kTopPadBytes);
  return AllocatorTuning::kApplied;
#else
  return AllocatorTuning::kUnsupported;
#endif
}

EnvLookup ProcessEnv() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    if (!v) return std::nullopt;
    return std::string(v);
  };
}

}  // namespace eh
