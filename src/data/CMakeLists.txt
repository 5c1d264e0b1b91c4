# Sources of the 'data' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/amass.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/atlas_convention.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/regions.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/smplx_regions.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/xhumans.cpp
)
