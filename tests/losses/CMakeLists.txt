# Tests of the 'losses' area: spa_add_test(test_losses file.cpp ...)
