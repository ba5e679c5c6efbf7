#include "agents/precision.h"

#include <fstream>
#include <sstream>

namespace eh::agents {
namespace {

// Whether `flags` (one "flags : a b c" line's words) holds `word` as a whole word.
bool HasWord(std::string_view flags, std::string_view word) {
  size_t pos = 0;
  while ((pos = flags.find(word, pos)) != std::string_view::npos) {
    const bool starts = pos == 0 || flags[pos - 1] == ' ' || flags[pos - 1] == '\t';
    const size_t end = pos + word.size();
    const bool ends =
        end == flags.size() || flags[end] == ' ' || flags[end] == '\n' || flags[end] == '\t';
    if (starts && ends) return true;
    pos = end;
  }
  return false;
}

}  // namespace

bool CpuInfoHasBf16(std::string_view cpuinfo) {
  // Only the feature lines count ("flags" on x86, "Features" on Arm), so a model name that
  // happens to contain a flag's letters cannot pass.
  size_t start = 0;
  while (start < cpuinfo.size()) {
    size_t end = cpuinfo.find('\n', start);
    if (end == std::string_view::npos) end = cpuinfo.size();
    const std::string_view line = cpuinfo.substr(start, end - start);
    const size_t colon = line.find(':');
    if (colon != std::string_view::npos) {
      std::string_view key = line.substr(0, colon);
      while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.remove_suffix(1);
      const std::string_view value = line.substr(colon + 1);
      if (key == "flags" && (HasWord(value, "avx512_bf16") || HasWord(value, "amx_bf16"))) {
        return true;
      }
      if (key == "Features" && HasWord(value, "bf16")) return true;
    }
    start = end + 1;
  }
  return false;
}

std::string PrecisionUnsupportedBecause(Precision precision) {
  if (precision != Precision::kBf16) return "";
  // The host's CPU does not change while the process runs: /proc/cpuinfo is read once, not for
  // every planned run that asks for bf16.
  static const std::string kWhy = [] {
    std::ifstream in("/proc/cpuinfo");
    std::stringstream text;
    text << in.rdbuf();
    if (CpuInfoHasBf16(text.str())) return std::string();
    return std::string(
        "precision bf16 needs a CPU with native bfloat16 instructions (x86 avx512_bf16 or "
        "amx_bf16, Arm bf16), which /proc/cpuinfo does not list here; without them bf16 is "
        "emulated and slower than fp32: use \"precision\": \"fp32\"");
  }();
  return kWhy;
}

}  // namespace eh::agents
