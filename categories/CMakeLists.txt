# Task tags and the task table type, category cells and their matching rules. Pure data and
# logic: no environments (the built-in tasks' rows are the suites' catalogue).
add_library(eh_categories STATIC properties.cc tasks.cc category.cc)
embed_text_file(eh_categories kCategoriesJson ${CMAKE_CURRENT_SOURCE_DIR}/data/categories.json)
target_link_libraries(eh_categories PUBLIC eh_common nlohmann_json::nlohmann_json)
evalharness_warnings(eh_categories)
