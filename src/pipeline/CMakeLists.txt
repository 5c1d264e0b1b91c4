# The engines behind animate, compose, eval and export (docs/ARCHITECTURE.md "pipeline").
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/animate.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/composite_avatar.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/evaluate.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/export_avatar.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fixed_topology.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/motion_source.cpp
)
