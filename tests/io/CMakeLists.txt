# Tests of the 'io' area: numpy and Python's pickle are the real producers and consumers.
spa_add_test(test_io test_npy.cpp test_pickle.cpp test_mesh_io.cpp)
# Replays fuzz/corpus/* and fuzz/regressions/* through the fuzzers' work (fuzz/fuzz_targets.h) in
# forked children under memory and time limits (seconds in all).
spa_add_test(test_io_replay test_fuzz_replay.cpp)
target_include_directories(test_io_replay PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
