// CSV output fields as RFC 4180 quotes them, said once for every CSV the project writes
// (query and list tables, reports).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace eh {

/// `value` as one CSV field: unchanged when it holds no comma, quote or line break, else wrapped
/// in double quotes with each quote doubled. A value that is not a number and starts with =, +,
/// -, @, tab or CR is prefixed with ' first, so a spreadsheet shows it instead of running it.
std::string CsvField(std::string_view value);

/// One CSV record: the fields through CsvField, comma-separated, ending in a newline.
std::string CsvLine(const std::vector<std::string>& fields);

}  // namespace eh
