# docs/reference/ is generated from the code (scripts/gen_reference.py: the verbs' --help, the
# training config's keys and defaults, the Python module's docstrings, the files a tiny run
# writes). Reference.UpToDate fails, with a diff, when the committed files differ from what the
# built spa-cli and Python module give; regenerate with `python3 scripts/gen_reference.py --write`.
# Required: without python3 or the Python module it fails instead of being skipped.
# Included from tests/CMakeLists.txt with add_subdirectory(reference).
if(SPA_PYTHON_EXECUTABLE AND TARGET spa_python)
  add_test(NAME Reference.UpToDate
           COMMAND ${SPA_PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/gen_reference.py --check
                   --root ${PROJECT_SOURCE_DIR} --cli $<TARGET_FILE:spa-cli> --python-path ${CMAKE_BINARY_DIR}/python)
else()
  add_test(NAME Reference.UpToDate
           COMMAND sh -c "echo 'Reference.UpToDate needs /usr/bin/python3 (python3, python3-numpy) and the spa_python module (pybind11-dev): install them and reconfigure' >&2; exit 1")
endif()
set_tests_properties(Reference.UpToDate PROPERTIES TIMEOUT 300 ENVIRONMENT "OMP_WAIT_POLICY=passive")
