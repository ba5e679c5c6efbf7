// A query result as JSON rows ([{column: value}, ...]): what `query --format json` prints, and
// what tests that only read results compare, said once.
#pragma once

#include <nlohmann/json.hpp>

#include "results_db/records.h"

namespace eh::db {

/// One cell as JSON: null, an integer, a double or a string (bytes that are not UTF-8 become
/// U+FFFD, so any stored text can be printed).
nlohmann::json CellJson(const Cell& cell);

/// One row as an object keyed by column name (`columns` in the query's order).
nlohmann::json RowJson(const std::vector<std::string>& columns, const std::vector<Cell>& row);

/// Every row as an object keyed by column name, in row order.
nlohmann::json RowsJson(const QueryResult& result);

}  // namespace eh::db
