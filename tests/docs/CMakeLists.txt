# Documentation checks on the tracked text (no build products needed): no figure dated by the work
# sitting that produced it, no absolute path of one machine (tests/docs_check.py says what counts
# and what is allowed). Included from tests/CMakeLists.txt with add_subdirectory(docs).
if(SPA_PYTHON_EXECUTABLE)
  set(_spa_docs_check ${CMAKE_CURRENT_SOURCE_DIR}/../docs_check.py)
  add_test(NAME Docs.NoFigureDatedBySitting
           COMMAND ${SPA_PYTHON_EXECUTABLE} ${_spa_docs_check} --check sittings ${PROJECT_SOURCE_DIR})
  add_test(NAME Docs.NoMachineSpecificPaths
           COMMAND ${SPA_PYTHON_EXECUTABLE} ${_spa_docs_check} --check paths ${PROJECT_SOURCE_DIR})
endif()
