// libFuzzer target: the import parser (CSV and JSON rows of published results) must turn any
// byte string into rows or a line-numbered error value, never a crash, hang, leak or
// sanitizer report. The first byte picks the format so both parsers and the sniffer are driven.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "reports/import.h"
#include "suites/builtin_tasks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const kFormats[] = {"auto", "csv", "json"};
  const std::string format = kFormats[data[0] % 3];
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  (void)eh::reports::ParseCsv(text);
  auto rows = eh::reports::ParseImport(text, format, "fuzz", eh::suites::BuiltinTaskTable());
  if (rows) {
    // Accepted rows must be storable: a task and a finite score each.
    for (const auto& r : *rows) {
      if (r.spec.task.empty() || !std::isfinite(r.score)) __builtin_trap();
    }
  }
  return 0;
}
