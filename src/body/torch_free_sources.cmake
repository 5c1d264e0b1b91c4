# The body sources that build without LibTorch: the model file reader and validator, the params
# reader and the Eigen forward pass. spa_core compiles them like the rest of body/; the `spa`
# front (apps/, library spa_front_io) compiles them with the io list for `model-info` and a
# one-frame `pose` (issue #23). Set SPA_ROOT to the repository root before include().
set(SPA_TORCH_FREE_BODY_SOURCES
  ${SPA_ROOT}/src/core/json.cpp
  ${SPA_ROOT}/src/body/kintree.cpp
  ${SPA_ROOT}/src/body/model_info.cpp
  ${SPA_ROOT}/src/body/param_arrays.cpp
  ${SPA_ROOT}/src/body/parts.cpp
  ${SPA_ROOT}/src/body/smplx_check.cpp
  ${SPA_ROOT}/src/body/smplx_eigen.cpp
  ${SPA_ROOT}/src/body/smplx_file.cpp)
