# The Python client (clients/python) as a package: a venv made with --system-site-packages, an
# offline pip install into it, and the client's unittests run with the venv's interpreter on
# databases the built CLI makes (label e2e, like the other tests that run the binary; python to
# select it alone: `ctest -L python`). Needs /usr/bin/python3 with python3-venv, -pip,
# -setuptools, -wheel, -numpy, -pandas and -scipy (scripts/install-deps.sh).
add_test(NAME PythonClient.InstallsOfflineAndReadsResults
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_client_tests.sh $<TARGET_FILE:evalharness>)
set_tests_properties(PythonClient.InstallsOfflineAndReadsResults PROPERTIES
                     LABELS "e2e;python" TIMEOUT 120)

# scripts/reproduction_bar.py (standard library only) on hand-built tables.
add_test(NAME ReproductionBar.CountsOnHandBuiltTables
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reproduction_bar_test.py)
set_tests_properties(ReproductionBar.CountsOnHandBuiltTables PROPERTIES LABELS "python" TIMEOUT 60)
