# End-to-end tests of the evalharness CLI: they run the built binary on tiny budgets in temporary
# directories (label e2e; `ctest -L e2e`). Needs the parent's include(GoogleTest) and GTest.
add_executable(e2e_tests cli_test.cc reliability_test.cc slurm_test.cc)
target_link_libraries(e2e_tests PRIVATE eh_results_db GTest::gtest_main nlohmann_json::nlohmann_json)
# slurm_test.cc starts tests/e2e/slurm/minicluster.sh from the source tree.
target_compile_definitions(e2e_tests PRIVATE EVALHARNESS_BIN="$<TARGET_FILE:evalharness>"
                                             EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(e2e_tests evalharness)
evalharness_warnings(e2e_tests)
# Groups of the same binary, for ctest's labels and scheduling (labels are regular expressions
# to ctest: -L e2e selects both e2e and e2e-slow):
# - e2e-slow: end-to-end training of the libtorch learners, Chromium and the Slurm cluster (the
#   release pass runs them; the sanitized pass leaves them out with -LE slow);
# - the Slurm tests start one cluster on fixed ports (RESOURCE_LOCK), and, like the tests that
#   time kills, stops and concurrent writers, take both cores (PROCESSORS 2) so `-j` cannot
#   squeeze their timing;
# - e2e-pipeline: whole cells through the rendering, video and arcade pipelines, and the same
#   command in two fresh databases; their code is unit-tested under the sanitizers, so the
#   sanitized pass leaves these out too;
# - e2e-signals: kills, stops and timeouts of whole commands and their workers (PROCESSORS 2);
#   they test process timing, the journal and resume code they reach is unit-tested under the
#   sanitizers, and the sanitized pass leaves them out too (-LE "slow|pipeline|signals");
# - everything else.
set(E2E_TRAINING "CliTest.SacTrains*:CliTest.FamilyLearners*:CliTest.WorldModels*:CliTest.DerTrains*:ReportE2e.HtmlReport*")
set(E2E_PIPELINE "CliTest.NaturalVideoCell*:CliTest.AtariCell*:CliTest.SameCommandInFreshDatabases*:CliTest.UserCategoriesFile")
set(E2E_TIMED "Reliability.*:CliTest.Concurrent*")
set(E2E_SIGNALS "Reliability.AKilledWorker*:Reliability.RandomKills*:LearnerResume.*:CliTest.CommandPastItsTimeout*:CliTest.KilledRun*:CliTest.Sigterm*:CliTest.AStalled*")
gtest_discover_tests(e2e_tests TEST_FILTER "${E2E_TRAINING}"
                     PROPERTIES LABELS e2e-slow TIMEOUT 400)
gtest_discover_tests(e2e_tests TEST_FILTER "SlurmTest.*"
                     PROPERTIES LABELS e2e-slow TIMEOUT 400 RESOURCE_LOCK slurm PROCESSORS 2)
gtest_discover_tests(e2e_tests TEST_FILTER "${E2E_SIGNALS}"
                     PROPERTIES LABELS e2e-signals TIMEOUT 400 PROCESSORS 2)
gtest_discover_tests(e2e_tests TEST_FILTER "${E2E_TIMED}-${E2E_SIGNALS}"
                     PROPERTIES LABELS e2e TIMEOUT 400 PROCESSORS 2)
gtest_discover_tests(e2e_tests TEST_FILTER "${E2E_PIPELINE}"
                     PROPERTIES LABELS e2e-pipeline TIMEOUT 400)
gtest_discover_tests(e2e_tests TEST_FILTER "*-${E2E_TRAINING}:SlurmTest.*:${E2E_TIMED}:${E2E_SIGNALS}:${E2E_PIPELINE}"
                     PROPERTIES LABELS e2e TIMEOUT 400)

# Import and the HTML report in headless Chromium (cairo reads the screenshot back).
target_sources(e2e_tests PRIVATE report_html_test.cc)
target_link_libraries(e2e_tests PRIVATE PkgConfig::CAIRO)
# External agents through the CLI (Python clients run with /usr/bin/python3; the example plugin).
add_executable(protocol_e2e_tests protocol_cli_test.cc tasks_cli_test.cc)
target_link_libraries(protocol_e2e_tests PRIVATE eh_results_db GTest::gtest_main
                                                 nlohmann_json::nlohmann_json)
target_compile_definitions(protocol_e2e_tests PRIVATE
  EVALHARNESS_BIN="$<TARGET_FILE:evalharness>"
  EVALHARNESS_EXAMPLE_PLUGIN="$<TARGET_FILE:eh_sticky_random>"
  EVALHARNESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(protocol_e2e_tests evalharness eh_sticky_random)
evalharness_warnings(protocol_e2e_tests)
# The Python SAC client trains with PyTorch: slow, like the built-in learners' e2e tests.
# The examples import the client as an installed package; these tests run them with
# /usr/bin/python3 on the source tree's copy instead (docs/python.md installs it).
gtest_discover_tests(protocol_e2e_tests TEST_FILTER "ProtocolCliTest.OneOffTorchSac*"
                     PROPERTIES LABELS e2e-slow TIMEOUT 180
                                ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
gtest_discover_tests(protocol_e2e_tests TEST_FILTER "*-ProtocolCliTest.OneOffTorchSac*"
                     PROPERTIES LABELS e2e TIMEOUT 180
                                ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")

# `cmake --install` into a temporary prefix, and the installed binary and module from there.
if(EVALHARNESS_WITH_TORCH)
  set(E2E_WITH_TORCH ON)
else()
  set(E2E_WITH_TORCH OFF)
endif()
add_test(NAME Install.BinaryAndModuleWorkFromThePrefix
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR}
                 ${E2E_WITH_TORCH})
set_tests_properties(Install.BinaryAndModuleWorkFromThePrefix PROPERTIES LABELS e2e TIMEOUT 300)
