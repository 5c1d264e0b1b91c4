# Tests of the 'body' area: spa_add_test(test_body file.cpp ...)
spa_add_test(test_synthetic_model test_synthetic_model.cpp)
