# Tests of the 'mesh' area: spa_add_test(test_mesh file.cpp ...)
spa_add_test(test_mesh test_marching_cubes.cpp test_mesher.cpp test_point_projection.cpp)
