# The core and io sources that build without LibTorch, in one list: the `spa` front's input
# checks (apps/, library spa_front_io) and the libFuzzer targets (fuzz/, spa_io_fuzz) compile
# exactly these. Set SPA_ROOT to the repository root before include().
set(SPA_TORCH_FREE_IO_SOURCES
  ${SPA_ROOT}/src/core/error.cpp
  ${SPA_ROOT}/src/core/fs.cpp
  ${SPA_ROOT}/src/core/huge_pages.cpp
  ${SPA_ROOT}/src/core/log.cpp
  ${SPA_ROOT}/src/core/mesh.cpp
  ${SPA_ROOT}/src/io/read_budget.cpp
  ${SPA_ROOT}/src/io/npy.cpp
  ${SPA_ROOT}/src/io/npz.cpp
  ${SPA_ROOT}/src/io/pickle.cpp
  ${SPA_ROOT}/src/io/ply.cpp
  ${SPA_ROOT}/src/io/obj.cpp
  ${SPA_ROOT}/src/io/image_io.cpp
  ${SPA_ROOT}/src/io/mesh_io.cpp)
set(SPA_TORCH_FREE_IO_INCLUDES ${SPA_ROOT}/include ${SPA_ROOT}/src/io ${STB_INCLUDE_DIR})
