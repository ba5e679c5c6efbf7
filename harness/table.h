// Plain-text tables, CSV and JSON for listings and query results.
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/enum_names.h"

namespace eh::harness {

/// What a command's --format asks for; each command accepts its own subset (OutputFormatNames).
enum class OutputFormat { kTable, kText, kJson, kCsv, kMarkdown, kHtml };

/// The names the --format options take, as users type them.
inline constexpr auto kOutputFormatNames =
    MakeEnumNames<OutputFormat>("format", {{OutputFormat::kTable, "table"},
                                           {OutputFormat::kText, "text"},
                                           {OutputFormat::kJson, "json"},
                                           {OutputFormat::kCsv, "csv"},
                                           {OutputFormat::kMarkdown, "md"},
                                           {OutputFormat::kHtml, "html"}});

/// The names of `formats`, in the order given (one command's choices, for its option check).
std::vector<std::string> OutputFormatNames(std::initializer_list<OutputFormat> formats);

/// A table of text cells with a header row.
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Space-aligned columns for a terminal.
std::string FormatAligned(const TextTable& t);

/// "3h05m", "12m04s", "45s" (a rounded duration for a person); "--" when not finite or negative.
std::string FormatDuration(double seconds);

/// RFC 4180 CSV (fields with commas, quotes or newlines are quoted).
std::string FormatCsv(const TextTable& t);

/// A JSON array of objects keyed by the header.
nlohmann::json ToJsonRows(const TextTable& t);

}  // namespace eh::harness
