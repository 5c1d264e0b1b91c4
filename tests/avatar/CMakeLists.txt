# Tests of the 'avatar' area: spa_add_test(test_avatar file.cpp ...)
