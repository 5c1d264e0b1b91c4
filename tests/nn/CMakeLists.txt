# Tests of the 'nn' area.
spa_add_test(test_nn test_nn.cpp)
