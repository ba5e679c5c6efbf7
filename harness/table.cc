#include "harness/table.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "common/csv.h"
#include "common/names.h"

namespace eh::harness {

std::vector<std::string> OutputFormatNames(std::initializer_list<OutputFormat> formats) {
  std::vector<std::string> names;
  names.reserve(formats.size());
  for (OutputFormat f : formats) names.emplace_back(kOutputFormatNames.ToString(f));
  return names;
}

std::string FormatAligned(const TextTable& t) {
  // What reaches a terminal: stored names and values with their control characters escaped,
  // measured after escaping so the columns stay aligned.
  const auto shown = [](const std::string& cell) { return Printable(cell); };
  std::vector<size_t> width(t.header.size(), 0);
  auto measure = [&](const std::vector<std::string>& row) {
    for (size_t i = 0; i < row.size() && i < width.size(); ++i) {
      width[i] = std::max(width[i], shown(row[i]).size());
    }
  };
  measure(t.header);
  for (const auto& r : t.rows) measure(r);
  std::string out;
  auto emit = [&](const std::vector<std::string>& row) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      const std::string cell = shown(row[i]);
      line += cell;
      if (i + 1 < row.size()) line += std::string(width[i] - cell.size() + 2, ' ');
    }
    out += line + "\n";
  };
  emit(t.header);
  for (const auto& r : t.rows) emit(r);
  return out;
}

std::string FormatCsv(const TextTable& t) {
  std::string out = CsvLine(t.header);
  for (const auto& r : t.rows) out += CsvLine(r);
  return out;
}

nlohmann::json ToJsonRows(const TextTable& t) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : t.rows) {
    nlohmann::json o = nlohmann::json::object();
    for (size_t i = 0; i < t.header.size() && i < r.size(); ++i) o[t.header[i]] = r[i];
    rows.push_back(o);
  }
  return rows;
}

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const auto t = static_cast<long>(s + 0.5);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

}  // namespace eh::harness
