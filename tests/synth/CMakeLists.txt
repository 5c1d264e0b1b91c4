# Tests of the 'synth' area (synthetic body model, motions, garments, subjects, analytic shapes).
spa_add_test(test_synth test_synthetic_model.cpp test_pose_sequence.cpp test_refine.cpp test_subject.cpp
           test_scan_capture.cpp)
