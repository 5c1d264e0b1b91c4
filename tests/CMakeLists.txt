# One GoogleTest executable per area (tests/<area>/ mirrors src/<area>/), all run by ctest.
include(GoogleTest)
add_library(spa_test_main STATIC test_main.cpp test_util.cpp)
target_link_libraries(spa_test_main PUBLIC spa_core GTest::gtest GTest::gmock)
target_include_directories(spa_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(spa_test_main PUBLIC SPA_PYTHON="${SPA_PYTHON_EXECUTABLE}"
                                                SPA_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
if(SPA_USE_PCH)
  target_precompile_headers(spa_test_main REUSE_FROM spa_core)
endif()

# spa_add_test(NAME src.cpp... [LIBS extra libs]) builds tests/<area>/NAME and registers its tests.
function(spa_add_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE spa_test_main ${T_LIBS})
  if(SPA_USE_PCH)
    target_precompile_headers(${name} REUSE_FROM spa_core)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=passive" TIMEOUT 600)
endfunction()

foreach(area core dist io body data geometry losses nn mesh avatar train eval render export pipeline synth cli)
  add_subdirectory(${area})
endforeach()
add_subdirectory(docs)  # tracked text: no figure dated by a sitting, no machine's paths
add_subdirectory(reference)  # docs/reference/ matches what the code gives (scripts/gen_reference.py --check)
add_subdirectory(fuzz)  # the libFuzzer targets build (clang) and run briefly

# The layer order of docs/ARCHITECTURE.md: no area includes one above it (issue #20).
if(SPA_PYTHON_EXECUTABLE)
  add_test(NAME Layers.IncludesFollowTheLayerOrder
           COMMAND ${SPA_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layers_check.py ${PROJECT_SOURCE_DIR})
endif()

# pytest of the Python module (tests/python), when it is built.
if(TARGET spa_python)
  add_subdirectory(python)
endif()
