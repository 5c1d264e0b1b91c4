# Tests of the 'mesh' area: spa_add_test(test_mesh file.cpp ...)
