# Sources of the 'body' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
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
