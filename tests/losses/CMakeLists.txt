# Tests of the 'losses' area.
spa_add_test(test_losses test_chamfer.cpp test_losses.cpp)
