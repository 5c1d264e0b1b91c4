# Tests of the 'geometry' area.
spa_add_test(test_geometry test_knn.cpp test_emd.cpp test_priced_kd_tree.cpp test_surface_sampling.cpp test_closest_point.cpp test_open_boundary.cpp)
