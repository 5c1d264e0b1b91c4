# libspa_open3d.so: Open3D's screened Poisson and samplers behind spa/mesh/open3d_plugin.h, loaded
# with dlopen by the "open3d" mesher and the benchmarks, so that no other command maps Open3D
# and the libraries it pulls in (issue #23). Only Open3D, Eigen and spa's headers: no LibTorch.
add_library(spa_open3d MODULE open3d_plugin.cpp)
target_include_directories(spa_open3d PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(spa_open3d PRIVATE Open3D::Open3D Eigen3::Eigen)
target_compile_options(spa_open3d PRIVATE -Wall -Wextra)
set_target_properties(spa_open3d PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                                            CXX_VISIBILITY_PRESET hidden)
