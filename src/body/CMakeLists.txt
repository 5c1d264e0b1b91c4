# Sources of the 'body' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  kinematic_tree.cpp
  parts.cpp
  rotation.cpp
  smplx_model.cpp
  smplx_params.cpp
)
