# Tests of the 'eval' area.
spa_add_test(test_eval test_surface_metrics.cpp)
