# Tests of the pipeline area. NOT BUILT YET (see src/pipeline/CMakeLists.txt):
# spa_add_test(test_pipeline test_pipeline.cpp LIBS spa_cli)
