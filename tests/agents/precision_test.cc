// The precision setting without torch (the CPU-flag check, and how the settings tables read,
// refuse and store it).
#include "agents/precision.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "agents/der/der_settings.h"
#include "agents/sac/sac_flavours.h"
#include "agents/sac/sac_settings.h"

namespace eh::agents {
namespace {

TEST(Precision, CpuInfoFlagsDecideBf16) {
  // Two x86 processors' feature lines, trimmed: one with AVX512_BF16, one with AVX2 only.
  EXPECT_TRUE(
      CpuInfoHasBf16("processor\t: 0\nflags\t\t: fpu sse2 avx2 avx512f avx512_bf16 vaes\n"));
  EXPECT_TRUE(CpuInfoHasBf16("flags\t: fpu amx_bf16 amx_tile\n"));
  EXPECT_FALSE(CpuInfoHasBf16("processor\t: 0\nflags\t\t: fpu sse2 avx2 avx512f avx512_vnni\n"));
  // Arm's Features line.
  EXPECT_TRUE(CpuInfoHasBf16("Features\t: fp asimd sve bf16 i8mm\n"));
  EXPECT_FALSE(CpuInfoHasBf16("Features\t: fp asimd sve i8mm\n"));
  // A flag's letters elsewhere do not count: another line, or inside a longer word.
  EXPECT_FALSE(CpuInfoHasBf16("model name\t: avx512_bf16 lookalike\nflags\t: fpu\n"));
  EXPECT_FALSE(CpuInfoHasBf16("flags\t: xavx512_bf16 avx512_bf16x\n"));
  EXPECT_FALSE(CpuInfoHasBf16(""));
}

TEST(Precision, Fp32RunsEverywhereAndBf16FollowsThisHostsFlags) {
  EXPECT_EQ(PrecisionUnsupportedBecause(Precision::kFp32), "");
  std::ifstream in("/proc/cpuinfo");
  std::stringstream text;
  text << in.rdbuf();
  const std::string why = PrecisionUnsupportedBecause(Precision::kBf16);
  EXPECT_EQ(why.empty(), CpuInfoHasBf16(text.str())) << why;
  if (!why.empty()) {
    EXPECT_NE(why.find("fp32"), std::string::npos) << why;
  }
}

TEST(Precision, SettingsTablesReadRefuseAndStoreIt) {
  sac::Hyper h;
  EXPECT_EQ(h.precision, Precision::kFp32);
  EXPECT_EQ(sac::ToJson(h).at("precision"), "fp32");
  // A misspelt name suggests the nearest; a number is not a name.
  auto typo = sac::ApplyConfig({{"precision", "bf61"}}, &h);
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean 'bf16'"), std::string::npos)
      << typo.error().message;
  auto number = sac::ApplyConfig({{"precision", 16}}, &h);
  ASSERT_FALSE(number);
  EXPECT_NE(number.error().message.find("takes a name (fp32, bf16)"), std::string::npos)
      << number.error().message;
  EXPECT_EQ(h.precision, Precision::kFp32);  // unchanged by the failures
  ASSERT_TRUE(sac::ApplyConfig({{"precision", "fp32"}}, &h));

  der::Hyper d = der::HyperFor(DerFlavour::kDer);
  auto bf16 = der::ApplyConfig({{"precision", "bf16"}}, &d);
  if (PrecisionUnsupportedBecause(Precision::kBf16).empty()) {
    ASSERT_TRUE(bf16) << bf16.error().message;
    EXPECT_EQ(d.precision, Precision::kBf16);
    EXPECT_EQ(der::ToJson(d).at("precision"), "bf16");
  } else {
    // Refused at planning, with the reason, on a CPU without the instructions.
    ASSERT_FALSE(bf16);
    EXPECT_NE(bf16.error().message.find("bfloat16"), std::string::npos);
  }
}

TEST(Precision, RangeTextNamesTheValues) {
  const auto& table = sac::Settings();
  const auto row = std::find_if(table.begin(), table.end(),
                                [](const auto& s) { return std::string(s.key) == "precision"; });
  ASSERT_NE(row, table.end());
  EXPECT_EQ(RangeText(*row), "one of fp32, bf16");
}

}  // namespace
}  // namespace eh::agents
