# Sources of the 'losses' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/chamfer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/emd_loss.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/normal_loss.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/regularizers.cpp
)
