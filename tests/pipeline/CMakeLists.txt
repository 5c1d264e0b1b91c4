spa_add_test(test_pipeline test_pipeline.cpp LIBS spa_cli)
