# Tests of the 'data' area.
spa_add_test(test_data test_prefetch.cpp test_regions.cpp test_amass.cpp test_xhumans_atlas.cpp)
