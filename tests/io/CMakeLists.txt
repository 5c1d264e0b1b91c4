# Tests of the 'io' area: numpy and Python's pickle are the real producers and consumers.
spa_add_test(test_io test_npy.cpp test_pickle.cpp test_mesh_io.cpp)
