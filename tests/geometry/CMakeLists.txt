# Tests of the 'geometry' area: spa_add_test(test_geometry file.cpp ...)
