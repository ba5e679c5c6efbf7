// Plain-text tables, CSV and JSON for listings and query results.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace eh::harness {

/// A table of text cells with a header row.
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Space-aligned columns for a terminal.
std::string FormatAligned(const TextTable& t);

/// RFC 4180 CSV (fields with commas, quotes or newlines are quoted).
std::string FormatCsv(const TextTable& t);

/// A JSON array of objects keyed by the header.
nlohmann::json ToJsonRows(const TextTable& t);

}  // namespace eh::harness
