target_sources(spa_core PRIVATE
  gltf_export.cpp
)
