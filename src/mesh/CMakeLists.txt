# Sources of the 'mesh' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  marching_cubes.cpp
  mesh_checks.cpp
  face_subset.cpp
  stray_pieces.cpp
  mesher.cpp
  spectral_poisson.cpp
  point_projection.cpp
  shell_thickening.cpp
  open3d_loader.cpp
)
# Last place the loader looks for libspa_open3d.so: this build's folder (tests run from sub-folders).
set_source_files_properties(open3d_loader.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/src
                            PROPERTIES COMPILE_DEFINITIONS SPA_PLUGIN_BUILD_DIR="${CMAKE_BINARY_DIR}")
# FFTW (single precision, threaded) for the spectral Poisson solver; Debian's libfftw3-dev ships
# pkg-config files only (docs/METHOD.md section 13).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SPA_FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
find_library(SPA_FFTW3F_THREADS fftw3f_threads REQUIRED)
target_link_libraries(spa_core PUBLIC ${SPA_FFTW3F_THREADS} PkgConfig::SPA_FFTW3F)
