# The SQLite results store: schema, migrations, idempotent writes, run claiming. Knows nothing of
# agents, suites or categories: it stores names, settings and numbers.
add_library(eh_results_db STATIC database.cc database_import.cc database_open.cc database_query.cc
                          database_runs.cc episode_journal.cc layout.cc merge.cc query_json.cc schema.cc)
target_link_libraries(eh_results_db PUBLIC eh_common nlohmann_json::nlohmann_json
                                      PRIVATE SQLiteCpp PkgConfig::SQLITE3)
evalharness_warnings(eh_results_db)
