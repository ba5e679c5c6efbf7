include(GoogleTest)
# Every test target includes from the source root, whatever it links: "tests/support/..." (the
# helpers shared by more than one folder) and a folder's own "tests/<folder>/..." resolve anywhere.
include_directories(${PROJECT_SOURCE_DIR})
# Unit-test binaries do not sit beside the modules (build/harness/): they find the video decoder
# through the last place the loader looks.
set(EVALHARNESS_TEST_ENV "EVALHARNESS_VIDEO_MODULE=${PROJECT_BINARY_DIR}/harness/libeh_video.so")
# The tree mirrors the source folders: one GoogleTest binary per library (tests/common for
# eh_common, tests/agents/external for eh_agents_external, ...), plus the end-to-end CLI tests.
foreach(dir IN LISTS EVALHARNESS_LIBRARY_DIRS)
  add_subdirectory(${dir})
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/CMakeLists.txt)
  add_subdirectory(e2e)
endif()
# The Python client package: installed into a temporary venv, then its tests (/usr/bin/python3).
add_subdirectory(python)
