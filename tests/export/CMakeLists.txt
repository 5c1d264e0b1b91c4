spa_add_test(test_export test_gltf_export.cpp)
# Animated / baked glTF read back by an independent evaluator, and the validator and browser
# tests (node from web/; they skip with the reason when node or web/node_modules is missing).
spa_add_test(test_gltf_animation test_gltf_animation.cpp gltf_eval.cpp web_fixture.cpp LIBS spa_cli)
# The browser test runs `spa-cli view`.
target_compile_definitions(test_gltf_animation PRIVATE SPA_CLI_PATH="$<TARGET_FILE:spa-cli>")
add_dependencies(test_gltf_animation spa-cli)
