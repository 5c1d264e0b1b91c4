# Tests of the dist area: environment parsing, the process group on loopback (threads of one
# process), and data-parallel `spa-cli train` / `spa-cli launch` runs (processes).
spa_add_test(test_dist test_dist_env.cpp test_process_group.cpp test_dist_train.cpp dist_test_util.cpp)
# The training tests run build/spa-cli.
add_dependencies(test_dist spa-cli)
target_compile_definitions(test_dist PRIVATE SPA_BUILD_DIR="${CMAKE_BINARY_DIR}")
