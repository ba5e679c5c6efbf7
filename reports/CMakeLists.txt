# Statistics and report rendering over the results database. Never runs environments.
# BuildReport's steps: report.cc puts together report_scoring.cc, report_rows.cc and
# report_comparisons.cc (report_internal.h).
add_library(eh_reports STATIC statistics.cc report.cc report_scoring.cc report_rows.cc
                               report_comparisons.cc report_json.cc report_text.cc import.cc plots.cc
                               variants.cc
                               html.cc)
target_link_libraries(eh_reports PUBLIC eh_results_db eh_categories eh_common fmt::fmt
                                        nlohmann_json::nlohmann_json
                                 PRIVATE PkgConfig::CAIRO)
evalharness_warnings(eh_reports)
