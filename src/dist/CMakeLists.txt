# Sources of the 'dist' area (see docs/ARCHITECTURE.md): c10d process groups for data-parallel runs.
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/dist_env.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/gradient_sync.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/process_group.cpp
)
