include(GoogleTest)
# Unit-test binaries do not sit beside the modules (build/harness/): they find the video decoder
# through the last place the loader looks.
set(EVALHARNESS_TEST_ENV "EVALHARNESS_VIDEO_MODULE=${PROJECT_BINARY_DIR}/harness/libeh_video.so")
# One GoogleTest binary per library, plus the end-to-end CLI tests.
add_subdirectory(categories)
add_subdirectory(results_db)
add_subdirectory(reports)
add_subdirectory(harness)
add_subdirectory(suites)
add_subdirectory(protocol)
add_subdirectory(agents)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/CMakeLists.txt)
  add_subdirectory(e2e)
endif()
# The Python client package: installed into a temporary venv, then its tests (/usr/bin/python3).
add_subdirectory(python)
