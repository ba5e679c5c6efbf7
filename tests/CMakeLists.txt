include(GoogleTest)
add_subdirectory(suites)
