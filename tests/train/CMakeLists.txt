# Tests of the train area.
spa_add_test(test_train test_options.cpp test_presets.cpp test_train.cpp test_garment_prior.cpp test_garment_coupling.cpp test_garment_skinning_fit.cpp)
