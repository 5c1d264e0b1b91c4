spa_add_test(test_cli test_cli.cpp LIBS spa_cli)
