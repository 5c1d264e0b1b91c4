# The engines behind animate, compose, eval and export (docs/ARCHITECTURE.md "pipeline").
target_sources(spa_core PRIVATE
  animate.cpp
  composite_avatar.cpp
  evaluate.cpp
  export_avatar.cpp
  motion_source.cpp
)
