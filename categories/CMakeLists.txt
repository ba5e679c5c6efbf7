# Task tags, category cells and their matching rules. Pure data and logic: no environments.
add_library(eh_categories STATIC properties.cc tasks.cc category.cc)
embed_text_file(eh_categories kCategoriesJson ${CMAKE_CURRENT_SOURCE_DIR}/data/categories.json)
embed_text_file(eh_categories kAtariNormalisationCsv
                ${CMAKE_CURRENT_SOURCE_DIR}/data/atari100k_random_human.csv)
target_link_libraries(eh_categories PUBLIC eh_common nlohmann_json::nlohmann_json)
evalharness_warnings(eh_categories)
