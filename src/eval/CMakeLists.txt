# Sources of the 'eval' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/closest_point.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/inside_outside.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/surface_metrics.cpp
)
