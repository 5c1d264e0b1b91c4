# What the verbs and the benchmarks share (common options, argument parsing): both link it, so
# that bench never needs the CLI (no cycle between spa_cli and spa_bench).
add_library(spa_cli_util STATIC cli/cli_util.cpp)
target_link_libraries(spa_cli_util PUBLIC spa_core)
if(SPA_USE_PCH)
  target_precompile_headers(spa_cli_util REUSE_FROM spa_core)
endif()

# spa view's HTTP server on cpp-httplib, apart so that httplib's defines (which must match how
# Debian built the library) reach no other source, and without the LibTorch precompiled header.
add_library(spa_view_server STATIC cli/static_server.cpp)
target_link_libraries(spa_view_server PUBLIC spa_core PRIVATE PkgConfig::SPA_HTTPLIB OpenSSL::Crypto)

# The CLI: verbs live in a library so tests can call run_cli(); main.cpp only converts argv.
add_library(spa_cli STATIC
  cli/run_cli.cpp
  cli/verb_animate.cpp
  cli/verb_bench.cpp
  cli/verb_compose.cpp
  cli/verb_demo.cpp
  cli/demo_report.cpp
  cli/verb_eval.cpp
  cli/verb_launch.cpp
  cli/verb_make_body_model.cpp
  cli/verb_make_subject.cpp
  cli/verb_model_info.cpp
  cli/verb_pose.cpp
  cli/verb_render.cpp
  cli/verb_train.cpp
  cli/verb_view.cpp
)
target_link_libraries(spa_cli PUBLIC spa_core spa_cli_util spa_bench spa_view_server)
if(SPA_USE_PCH)
  target_precompile_headers(spa_cli REUSE_FROM spa_core)
endif()

# Two programs (issue #23). spa-cli is the full program (LibTorch and everything). spa, the one
# users run, is a small front without LibTorch: it answers --version, --help and `VERB --help`
# from text spa-cli printed at build time (spa_help.inc) and execs spa-cli for everything else.
add_executable(spa-cli main.cpp)
target_link_libraries(spa-cli PRIVATE spa_cli)
set_target_properties(spa-cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

set(SPA_HELP_INC ${CMAKE_CURRENT_BINARY_DIR}/generated/spa_help.inc)
add_custom_command(OUTPUT ${SPA_HELP_INC}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=1 $<TARGET_FILE:spa-cli> --dump-help ${SPA_HELP_INC}
  DEPENDS spa-cli
  COMMENT "Capturing every verb's --help from spa-cli for the spa front")
# The io readers the front checks inputs with (no LibTorch: the same list the fuzzers build), and
# the body model reader and Eigen forward pass it runs model-info and one-frame poses with.
set(SPA_ROOT ${PROJECT_SOURCE_DIR})
include(${PROJECT_SOURCE_DIR}/src/io/torch_free_sources.cmake)
include(${PROJECT_SOURCE_DIR}/src/body/torch_free_sources.cmake)
add_library(spa_front_io STATIC ${SPA_TORCH_FREE_IO_SOURCES} ${SPA_TORCH_FREE_BODY_SOURCES})
target_include_directories(spa_front_io PUBLIC ${SPA_TORCH_FREE_IO_INCLUDES})
target_compile_definitions(spa_front_io PUBLIC SPA_VERSION="${PROJECT_VERSION}" SPA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(spa_front_io PUBLIC Eigen3::Eigen ZLIB::ZLIB PkgConfig::SPA_LIBDEFLATE fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
add_executable(spa front.cpp front_verbs.cpp params_precheck.cpp ${SPA_HELP_INC})
target_link_libraries(spa PRIVATE spa_front_io)
target_include_directories(spa PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(spa PRIVATE -Wall -Wextra)
set_target_properties(spa PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# Building `spa` builds what it runs: spa-cli, and the Open3D plugin when enabled.
if(TARGET spa_open3d)
  add_dependencies(spa spa_open3d)
endif()
