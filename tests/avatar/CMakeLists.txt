# Tests of the avatar area.
spa_add_test(test_avatar test_skinning.cpp test_avatar.cpp test_body_correctives.cpp)
