# Tests of the 'body' area: spa_add_test(test_body file.cpp ...)
