# The CLI: verbs live in a library so tests can call run_cli(); main.cpp only converts argv.
add_library(spa_cli STATIC
  cli/cli_util.cpp
  cli/run_cli.cpp
  cli/verb_animate.cpp
  cli/verb_bench.cpp
  cli/verb_compose.cpp
  cli/verb_demo.cpp
  cli/verb_eval.cpp
  cli/verb_make_body_model.cpp
  cli/verb_make_subject.cpp
  cli/verb_model_info.cpp
  cli/verb_pose.cpp
  cli/verb_render.cpp
  cli/verb_train.cpp
)
target_link_libraries(spa_cli PUBLIC spa_core spa_bench)
if(SPA_USE_PCH)
  target_precompile_headers(spa_cli REUSE_FROM spa_core)
endif()

add_executable(spa main.cpp)
target_link_libraries(spa PRIVATE spa_cli)
set_target_properties(spa PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
