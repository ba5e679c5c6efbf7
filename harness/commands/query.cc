// `evalharness query "SQL"`: the database opened read-only, so no query can change it.
#include <fmt/format.h>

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
  }

  int Execute() override {
    auto db = db::Database::Open(common_.db_path, db::OpenMode::kReadOnly);
    if (!db) return ReportError(db.error());
    auto r = db->Query(sql_);
    if (!r) return ReportError(r.error());
    if (format_ == OutputFormat::kJson) {
      fmt::print("{}\n", db::RowsJson(*r).dump(2));
      return kExitOk;
    }
    TextTable t;
    t.header = r->columns;
    for (const auto& row : r->rows) {
      std::vector<std::string> cells;
      for (const auto& c : row) cells.push_back(CellText(c));
      t.rows.push_back(std::move(cells));
    }
    fmt::print("{}", format_ == OutputFormat::kCsv ? FormatCsv(t) : FormatAligned(t));
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string sql_;
  OutputFormat format_ = OutputFormat::kTable;
};

}  // namespace

std::unique_ptr<Command> MakeQueryCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<QueryCommand>(app, common);
}

}  // namespace eh::harness
