# Tests of the 'render' area: spa_add_test(test_render file.cpp ...)
