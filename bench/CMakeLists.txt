# Benchmark suites, run through `spa bench SUITE` (they link the core library like everything else).
add_library(spa_bench STATIC
  bench_util.cpp
  bench_animate.cpp
  bench_body.cpp
  bench_data.cpp
  bench_kernels.cpp
  bench_mesh.cpp
  bench_paper.cpp
  bench_startup.cpp
  bench_dist.cpp
)
target_include_directories(spa_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(spa_bench PUBLIC spa_core spa_cli_util)
if(SPA_USE_PCH)
  target_precompile_headers(spa_bench REUSE_FROM spa_core)
endif()
