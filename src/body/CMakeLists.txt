# Sources of the 'body' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  kinematic_tree.cpp
  params_io.cpp
  parts.cpp
  rotation.cpp
  smplx_load.cpp
  smplx_model.cpp
  smplx_params.cpp
)
