#include "results_db/query_json.h"

#include "common/utf8.h"

namespace eh::db {

nlohmann::json CellJson(const Cell& c) {
  if (std::holds_alternative<std::monostate>(c)) return nullptr;
  if (const auto* i = std::get_if<int64_t>(&c)) return *i;
  if (const auto* d = std::get_if<double>(&c)) return *d;
  // SQL can make text that is not UTF-8 (CAST(x'ff' AS TEXT)); JSON cannot hold it.
  return SanitizeUtf8(std::get<std::string>(c));
}

nlohmann::json RowJson(const std::vector<std::string>& columns, const std::vector<Cell>& row) {
  nlohmann::json o = nlohmann::json::object();
  for (size_t i = 0; i < row.size() && i < columns.size(); ++i) {
    o[SanitizeUtf8(columns[i])] = CellJson(row[i]);
  }
  return o;
}

nlohmann::json RowsJson(const QueryResult& result) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : result.rows) rows.push_back(RowJson(result.columns, row));
  return rows;
}

}  // namespace eh::db
