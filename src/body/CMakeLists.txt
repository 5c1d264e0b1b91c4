# Sources of the 'body' area (see docs/ARCHITECTURE.md); the LibTorch-free ones are listed in
# torch_free_sources.cmake (core/json.cpp there is compiled by core/ for spa_core).
target_sources(spa_core PRIVATE
  kinematic_tree.cpp
  kintree.cpp
  model_info.cpp
  param_arrays.cpp
  params_io.cpp
  parts.cpp
  pose_distance.cpp
  rotation.cpp
  smplx_check.cpp
  smplx_eigen.cpp
  smplx_file.cpp
  smplx_load.cpp
  smplx_model.cpp
  smplx_params.cpp
)
