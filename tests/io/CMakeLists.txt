# Tests of the 'io' area: spa_add_test(test_io file.cpp ...)
