spa_add_test(test_export test_gltf_export.cpp)
