// `evalharness query "SQL"`: the database opened read-only, so no query can change it.
#include <fmt/format.h>

#include <cstdio>

#include "common/csv.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/table.h"
#include "results_db/database.h"
#include "results_db/query_json.h"

namespace eh::harness {
namespace {

std::string CellText(const db::Cell& c) {
  if (std::holds_alternative<std::monostate>(c)) return "";
  if (const auto* i = std::get_if<int64_t>(&c)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&c)) return fmt::format("{:.17g}", *d);
  return std::get<std::string>(c);
}

class QueryCommand final : public Command {
 public:
  QueryCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("query", "Run a read-only SQL query on the results database");
    app_->add_option("sql", sql_, "The SQL statement")->required();
    AddEnumOption(
        app_, "--format", &format_, kOutputFormatNames,
        OutputFormatNames({OutputFormat::kTable, OutputFormat::kCsv, OutputFormat::kJson}),
        "table | csv | json");
    app_->add_option("--timeout", limits_.timeout_s,
                     "Seconds the query may run before it is stopped (0: no limit)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app_->add_option("--max-rows", limits_.max_rows, "Rows the query may return (0: no limit)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app_->add_option("--max-bytes", limits_.max_bytes,
                     "Bytes of values the query may return (0: no limit)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
  }

  int Execute() override {
    auto db = db::Database::Open(common_.db_path, db::OpenMode::kReadOnly);
    if (!db) return ReportError(db.error());
    if (format_ == OutputFormat::kTable) {
      // Aligned columns need every row first: the limits bound what is held.
      auto r = db->Query(sql_, limits_);
      if (!r) return ReportError(r.error());
      TextTable t;
      t.header = r->columns;
      for (const auto& row : r->rows) {
        std::vector<std::string> cells;
        for (const auto& c : row) cells.push_back(CellText(c));
        t.rows.push_back(std::move(cells));
      }
      fmt::print("{}", FormatAligned(t));
      return kExitOk;
    }
    // CSV and JSON are written row by row as SQLite produces them.
    std::vector<std::string> columns;
    int64_t n = 0;
    const bool json = format_ == OutputFormat::kJson;
    auto done = db->QueryEach(
        sql_, limits_,
        [&](const std::vector<std::string>& names) {
          columns = names;
          if (!json) fmt::print("{}", CsvLine(names));
        },
        [&](std::vector<db::Cell>&& row) {
          if (json) {
            // The layout of the whole array dumped with indent 2, one row at a time.
            std::string text = db::RowJson(columns, row).dump(2);
            std::string indented = "  ";
            for (const char c : text) {
              indented += c;
              if (c == '\n') indented += "  ";
            }
            fmt::print("{}{}", n == 0 ? "[\n" : ",\n", indented);
          } else {
            std::vector<std::string> cells;
            for (const auto& c : row) cells.push_back(CellText(c));
            fmt::print("{}", CsvLine(cells));
          }
          ++n;
        });
    if (json && done) fmt::print("{}\n", n == 0 ? "[]" : "\n]");
    std::fflush(stdout);
    if (!done) return ReportError(done.error());
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string sql_;
  OutputFormat format_ = OutputFormat::kTable;
  db::QueryLimits limits_{30.0, 1000000, int64_t{256} << 20};
};

}  // namespace

std::unique_ptr<Command> MakeQueryCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<QueryCommand>(app, common);
}

}  // namespace eh::harness
