# Sources of the 'avatar' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/avatar.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/body_anchors.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/body_correctives.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/body_skinning.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pose_avatar.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/semantic_samples.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/skinning.cpp
)
# Build-time revision, the fallback when git is not available at runtime (avatar provenance).
execute_process(COMMAND git rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE SPA_GIT_COMMIT_AT_CONFIGURE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(SPA_GIT_COMMIT_AT_CONFIGURE)
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/avatar.cpp APPEND PROPERTY COMPILE_DEFINITIONS
               SPA_GIT_COMMIT="${SPA_GIT_COMMIT_AT_CONFIGURE}")
endif()
