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
# Synthetic body model (spa/body/synthetic_model.h).
target_sources(spa_core PRIVATE
  synthetic_model.cpp
  synthetic_model_skeleton.cpp
  synthetic_model_surface.cpp
  synthetic_model_weights.cpp
  synthetic_model_blendshapes.cpp
  synthetic_model_hands.cpp
)
