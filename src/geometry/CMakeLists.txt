# Sources of the 'geometry' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/knn.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/emd.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/emd_json.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/priced_kd_tree.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/surface_sampling.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/surface_distance.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/embree_scene.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/closest_point.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/open_boundary.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/inside_outside.cpp
)
