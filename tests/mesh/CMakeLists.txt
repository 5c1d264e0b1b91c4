# Tests of the 'mesh' area: spa_add_test(test_mesh file.cpp ...)
spa_add_test(test_mesh test_marching_cubes.cpp test_mesher.cpp test_point_projection.cpp test_stray_pieces.cpp
             test_thin_shells.cpp)
if(TARGET spa_open3d)
  add_dependencies(test_mesh spa_open3d)  # the "open3d" mesher's tests load the plugin
endif()
