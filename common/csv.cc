#include "common/csv.h"

#include <cerrno>
#include <cstdlib>

namespace eh {

namespace {

// Whether all of `value` reads as one number ("-1.5", "+3", "1e-9"): such a cell is data, and a
// spreadsheet never takes it for a formula.
bool IsNumber(std::string_view value) {
  if (value.empty()) return false;
  const std::string text(value);
  char* end = nullptr;
  errno = 0;
  std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

}  // namespace

std::string CsvField(std::string_view value) {
  // A cell a spreadsheet would run as a formula (=, +, -, @ first; tab and CR too, which some
  // strip first) gets a leading ' that makes it text; numbers stay as they are.
  std::string guarded;
  if (!value.empty() &&
      std::string_view("=+-@\t\r").find(value.front()) != std::string_view::npos &&
      !IsNumber(value)) {
    guarded = "'" + std::string(value);
    value = guarded;
  }
  if (value.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(value);
  std::string quoted = "\"";
  for (char c : value) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string CsvLine(const std::vector<std::string>& fields) {
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) out += (i ? "," : "") + CsvField(fields[i]);
  return out + "\n";
}

}  // namespace eh
