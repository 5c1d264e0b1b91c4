# Sources of the 'data' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/amass.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/atlas.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/atlas_convention.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/clothing.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pose_sequence.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/refine_mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/regions.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sampling.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/scan_capture.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/smplx_regions.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_subject.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/xhumans.cpp
)
