# pytest of the Python module (issue #19), run by ctest with the module and spa-cli just built.
# One ctest entry per file, so that ctest -j 2 runs them side by side; the fixtures they share
# (a synthetic model, a subject, a tiny avatar) are built once under a lock (conftest.py).
foreach(suite body_model params_io avatar train errors hostile_arguments)
  add_test(NAME Python.${suite}
           COMMAND ${SPA_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.py)
  set_tests_properties(Python.${suite} PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SPA_CLI=$<TARGET_FILE:spa-cli>;SPA_PYTEST_FIXTURES=${CMAKE_CURRENT_BINARY_DIR}/fixtures;OMP_WAIT_POLICY=passive")
endforeach()
