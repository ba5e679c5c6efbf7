// libFuzzer target: the categories-file parser must turn any byte string into a CategorySet or
// an error value, never a crash, hang, leak or sanitizer report.
#include <cstddef>
#include <cstdint>
#include <string>

#include "categories/category.h"
#include "categories/tasks.h"
#include "suites/builtin_tasks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto set = eh::categories::CategorySet::Parse(text, "fuzz input", eh::suites::BuiltinTaskTable());
  if (set) {
    // Whatever was accepted must also be usable: membership of every task in every pipeline.
    for (const auto& task : eh::suites::BuiltinTaskTable().all()) {
      eh::categories::RunProperties run;
      run.task = &task;
      (void)set->CellsOf(run);
    }
    (void)set->Find("C1");
  }
  return 0;
}
