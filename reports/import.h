// `evalharness import`: published or external per-run results (CSV or JSON rows) turned into
// imported runs, validated completely before anything is stored.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "categories/properties.h"
#include "categories/tasks.h"
#include "common/status.h"
#include "results_db/database.h"

namespace eh::reports {

/// A CSV document: the header's column names and each data row with its first line number.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int64_t> lines;  ///< 1-based line of each row (the header is line 1)
};

/// The columns (CSV) or fields (JSON) an import row may have: agent, task, seed and score are
/// required; `step` makes rows the points of a learning curve.
const std::vector<std::string>& ImportColumns();

/// Parses RFC 4180 CSV (quoted fields, "" escapes, CRLF); blank lines and lines starting with
/// '#' are skipped. Unterminated quotes are kInvalidArgument with the line.
Result<CsvTable> ParseCsv(const std::string& text);

/// Parses and validates an import document ("csv" or "json"; "auto" guesses from the first
/// non-blank character). Every bad row (a task not in `tasks`, non-numeric score, bad seed or
/// pipeline value, duplicate key) is listed with its line number in one kInvalidArgument error.
Result<std::vector<db::ImportedRun>> ParseImport(const std::string& text, const std::string& format,
                                                 const std::string& source,
                                                 const categories::TaskTable& tasks);

/// What an import stored.
struct ImportSummary {
  int64_t import_id = 0;
  int64_t rows = 0;
  std::string format;
};

/// Reads `path`, parses it with ParseImport (tasks from `tasks`) and stores every row in one
/// transaction.
Result<ImportSummary> ImportFile(db::Database& db, const std::string& path,
                                 const std::string& source, const std::string& format,
                                 const categories::TaskTable& tasks);

/// Per-task normalisation overrides, keyed by task name.
using NormalisationOverrides = std::map<std::string, categories::Normalisation>;

/// Reads an overrides CSV with header `task,random,reference,source` (source optional); tasks
/// not in `tasks`, non-numeric values and reference == random are errors naming the line.
Result<NormalisationOverrides> LoadNormalisationOverrides(const std::string& path,
                                                          const categories::TaskTable& tasks);

}  // namespace eh::reports
