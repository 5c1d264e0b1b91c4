# Tests of the 'render' area.
spa_add_test(test_render test_renderer.cpp test_plot.cpp)
