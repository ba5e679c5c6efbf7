#include "common/allocator.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace eh {
namespace {

EnvLookup FakeEnv(std::map<std::string, std::string> vars) {
  return [vars = std::move(vars)](const std::string& name) -> std::optional<std::string> {
    auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

TEST(Allocator, UsersMallocOptionsWin) {
  EXPECT_FALSE(UserSetMallocOptions(FakeEnv({})));
  EXPECT_FALSE(UserSetMallocOptions(FakeEnv({{"OMP_NUM_THREADS", "1"}})));
  EXPECT_TRUE(UserSetMallocOptions(FakeEnv({{"MALLOC_TOP_PAD_", "0"}})));
  EXPECT_TRUE(UserSetMallocOptions(FakeEnv({{"MALLOC_MMAP_THRESHOLD_", "131072"}})));
  EXPECT_TRUE(UserSetMallocOptions(FakeEnv({{"GLIBC_TUNABLES", "glibc.malloc.trim_threshold=1"}})));
  // Tunables of other glibc parts are not a malloc choice.
  EXPECT_FALSE(UserSetMallocOptions(FakeEnv({{"GLIBC_TUNABLES", "glibc.pthread.rseq=0"}})));
  EXPECT_EQ(TuneAllocator(FakeEnv({{"MALLOC_TRIM_THRESHOLD_", "1"}})),
            AllocatorTuning::kUserChoice);
  // evalharness's own switch: "glibc" keeps glibc's defaults (for measuring the difference).
  EXPECT_TRUE(UserSetMallocOptions(FakeEnv({{"EVALHARNESS_MALLOC", "glibc"}})));
  EXPECT_FALSE(UserSetMallocOptions(FakeEnv({{"EVALHARNESS_MALLOC", "tuned"}})));
  EXPECT_EQ(TuneAllocator(FakeEnv({{"EVALHARNESS_MALLOC", "glibc"}})),
            AllocatorTuning::kUserChoice);
  EXPECT_TRUE(MallocChoiceIsValid(FakeEnv({})));
  EXPECT_TRUE(MallocChoiceIsValid(FakeEnv({{"EVALHARNESS_MALLOC", "glibc"}})));
  EXPECT_TRUE(MallocChoiceIsValid(FakeEnv({{"EVALHARNESS_MALLOC", "tuned"}})));
  EXPECT_FALSE(MallocChoiceIsValid(FakeEnv({{"EVALHARNESS_MALLOC", "glib"}})));
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerAllocator = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitizerAllocator = true;
#else
constexpr bool kSanitizerAllocator = false;
#endif
#else
constexpr bool kSanitizerAllocator = false;
#endif

TEST(Allocator, AppliesOnGlibcAndKeepsFreedBlocksInTheHeap) {
  const AllocatorTuning got = TuneAllocator(FakeEnv({}));
#if defined(__GLIBC__)
  if (kSanitizerAllocator) {
    EXPECT_EQ(got, AllocatorTuning::kUnsupported);
    return;
  }
  ASSERT_EQ(got, AllocatorTuning::kApplied);
  // A misspelt choice counts as "tuned" (main warns about it).
  EXPECT_EQ(TuneAllocator(FakeEnv({{"EVALHARNESS_MALLOC", "glib"}})), AllocatorTuning::kApplied);
  EXPECT_EQ(TuneAllocator(FakeEnv({{"EVALHARNESS_MALLOC", "tuned"}})), AllocatorTuning::kApplied);
  // An 8 MiB block (one pixel batch of floats) now comes from the heap rather than from its
  // own mapping, and freeing it keeps it there: the next block of that size reuses its pages.
  struct mallinfo2 before = mallinfo2();
  void* p = std::malloc(8 << 20);
  ASSERT_NE(p, nullptr);
  struct mallinfo2 during = mallinfo2();
  EXPECT_EQ(during.hblkhd, before.hblkhd);  // no new mmap'd bytes
  std::free(p);
  struct mallinfo2 after = mallinfo2();
  EXPECT_GE(after.fordblks, static_cast<size_t>(8 << 20));  // the freed block stayed in the heap
#else
  EXPECT_EQ(got, AllocatorTuning::kUnsupported);
#endif
}

TEST(Allocator, TheSpeedComparisonUsesTheSameSettings) {
  // benchmarks/compare_update_speed.py hands these values to both of its sides; if they drift, its
  // default no longer measures what evalharness runs with.
  std::ifstream in(EVALHARNESS_SOURCE_DIR "/benchmarks/compare_update_speed.py");
  ASSERT_TRUE(in) << "benchmarks/compare_update_speed.py not found";
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  EXPECT_EQ(kMmapThresholdBytes, 256 << 20);
  EXPECT_NE(s.find(R"("MALLOC_MMAP_THRESHOLD_": str(256 << 20))"), std::string::npos);
  EXPECT_EQ(kTrimThresholdBytes, 1 << 30);
  EXPECT_NE(s.find(R"("MALLOC_TRIM_THRESHOLD_": str(1 << 30))"), std::string::npos);
  EXPECT_EQ(kTopPadBytes, 64 << 20);
  EXPECT_NE(s.find(R"("MALLOC_TOP_PAD_": str(64 << 20))"), std::string::npos);
}

}  // namespace
}  // namespace eh
