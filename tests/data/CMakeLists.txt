# Tests of the 'data' area: spa_add_test(test_data file.cpp ...)
