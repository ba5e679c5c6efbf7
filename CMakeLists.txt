cmake_minimum_required(VERSION 3.22)
project(evalharness VERSION 0.1.0 LANGUAGES C CXX)

# Every library is a per-folder target; `evalharness` (harness/main.cc) only dispatches.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(EVALHARNESS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(EVALHARNESS_WERROR "Treat warnings in the project's own code as errors (CI's release build)" OFF)
option(EVALHARNESS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EVALHARNESS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(EVALHARNESS_FUZZ "Also build the libFuzzer targets (clang; implies EVALHARNESS_SANITIZE and adds coverage instrumentation to every library)" OFF)

# Every library is position-independent: the libtorch module (agents/) links the static ones.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
# The libtorch module's install folder (the loader also looks beside the binary, then here).
set(EVALHARNESS_INSTALL_MODULE_SUBDIR ${CMAKE_INSTALL_LIBDIR}/evalharness)
set(EVALHARNESS_INSTALL_MODULE_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/evalharness)

# The build's identity: stored with every run, and the libtorch module must carry the same one.
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE EVALHARNESS_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT EVALHARNESS_GIT_COMMIT)
  set(EVALHARNESS_GIT_COMMIT "unknown")
endif()
set(EVALHARNESS_BUILD_ID "${PROJECT_VERSION}+${EVALHARNESS_GIT_COMMIT}")

# ccache, when installed, for every compile (a user's own launcher wins).
find_program(EVALHARNESS_CCACHE ccache)
if(EVALHARNESS_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${EVALHARNESS_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${EVALHARNESS_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(EvalharnessWarnings)
include(EmbedFile)

include(Dependencies)

# One sanitized build serves the tests and the fuzz targets: with EVALHARNESS_FUZZ every library
# also gets libFuzzer's coverage instrumentation (the tests run as usual; the fuzz targets link
# libFuzzer's main). CI builds it with clang, which compiles these -O0 sanitized sources about
# 1.7x faster than GCC.
if(EVALHARNESS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EVALHARNESS_FUZZ needs clang: CC=clang CXX=clang++ cmake ...")
  endif()
  set(EVALHARNESS_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(EVALHARNESS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Executables are linked without PIE: UBSan keeps a descriptor per check site (~60 MB of .data
  # in the CLI at -O0), and as PIE each one is a relocation the loader applies at every start,
  # which made a sanitized `evalharness --version` cost 0.5 s and the tests spawn hundreds.
  add_link_options($<$<STREQUAL:$<TARGET_PROPERTY:TYPE>,EXECUTABLE>:-no-pie>)
endif()

# The libraries' folders, each after those it links; tests/ mirrors the same list.
set(EVALHARNESS_LIBRARY_DIRS common categories results_db suites protocol suites/external agents
                             reports harness)
foreach(dir IN LISTS EVALHARNESS_LIBRARY_DIRS)
  add_subdirectory(${dir})
endforeach()
add_subdirectory(examples/plugin)

if(EVALHARNESS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(EVALHARNESS_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(EVALHARNESS_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
