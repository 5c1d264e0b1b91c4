# Tests of the 'data' area.
spa_add_test(test_data test_sampling.cpp test_prefetch.cpp test_pose_sequence.cpp test_regions.cpp test_refine.cpp
             test_subject.cpp test_amass.cpp test_xhumans_atlas.cpp test_scan_capture.cpp)
