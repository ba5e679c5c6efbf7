# Utilities shared by every library: error values, name rules and suggestions, atomic writes,
# modules, UTF-8 checks, JSON nesting bounds, child processes, the glibc malloc settings of training processes.
add_library(eh_common STATIC status.cc names.cc files.cc module.cc utf8.cc csv.cc process.cc
                      allocator.cc json_depth.cc)
target_include_directories(eh_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(eh_common PUBLIC tl::expected fmt::fmt nlohmann_json::nlohmann_json
                                PRIVATE ${CMAKE_DL_LIBS})
# The build's identity (modules must match it) and where installed modules live.
target_compile_definitions(eh_common PRIVATE
  EVALHARNESS_BUILD_ID="${EVALHARNESS_BUILD_ID}"
  EVALHARNESS_INSTALL_MODULE_DIR="${EVALHARNESS_INSTALL_MODULE_DIR}")
evalharness_warnings(eh_common)
