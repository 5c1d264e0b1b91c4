# One core library; each area adds its sources with target_sources() in its own CMakeLists.txt.
add_library(spa_core STATIC)
target_include_directories(spa_core PUBLIC ${PROJECT_SOURCE_DIR}/include ${STB_INCLUDE_DIR}
                                        ${LEMON_INCLUDE_DIRS})
target_compile_features(spa_core PUBLIC cxx_std_17)
target_compile_definitions(spa_core PUBLIC SPA_VERSION="${PROJECT_VERSION}"
                                           SPA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# LibTorch's flags already say this; Open3D's target used to add it too (same flags either way).
target_compile_definitions(spa_core PUBLIC _GLIBCXX_USE_CXX11_ABI=1)
target_compile_options(spa_core PRIVATE -Wall -Wextra -Wno-unused-parameter)
# No Open3D here: it is a plugin loaded on demand (src/plugins, spa/mesh/open3d_plugin.h).
target_link_libraries(spa_core PUBLIC
  ${TORCH_LIBRARIES} Eigen3::Eigen nanoflann::nanoflann ZLIB::ZLIB PkgConfig::SPA_LIBDEFLATE CLI11::CLI11
  nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog embree
  ${LEMON_LIBRARIES} TinyGLTF::TinyGLTF Threads::Threads OpenMP::OpenMP_CXX ${CMAKE_DL_LIBS})
if(SPA_USE_PCH)
  target_precompile_headers(spa_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pch.h)
endif()

# Areas in layer order (docs/ARCHITECTURE.md; tests/layers_check.py enforces it).
foreach(area core dist io geometry losses nn body data mesh avatar train eval render export pipeline synth)
  add_subdirectory(${area})
endforeach()
if(SPA_WITH_OPEN3D)
  add_subdirectory(plugins)
endif()
