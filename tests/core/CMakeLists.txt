spa_add_test(test_core test_core.cpp)
