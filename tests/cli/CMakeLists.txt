spa_add_test(test_cli test_cli.cpp test_front_verbs.cpp test_static_server.cpp test_hostile_requests.cpp test_output_folders.cpp LIBS spa_cli)
# The process tests run build/spa (the front) and build/spa-cli.
add_dependencies(test_cli spa)
target_compile_definitions(test_cli PRIVATE SPA_BUILD_DIR="${CMAKE_BINARY_DIR}")
