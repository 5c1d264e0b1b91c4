target_sources(spa_core PRIVATE
  gltf_baked.cpp
  gltf_export.cpp
)
