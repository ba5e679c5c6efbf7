// The versioned schema: an ordered list of migrations, each taking version i-1 to i.
#pragma once

#include <string>
#include <vector>

namespace eh::db {

/// One migration step: the SQL that brings the schema from `version - 1` to `version`.
struct Migration {
  int version;
  std::string sql;
};

/// All migrations in order; the last one's version is the current schema version.
const std::vector<Migration>& Migrations();

}  // namespace eh::db
