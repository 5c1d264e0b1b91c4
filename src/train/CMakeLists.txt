# Sources of the 'train' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_coupling.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_skinning_fit.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_prior.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/loss_log.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/loss_plot.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/point_metrics.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/presets.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/train_options.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/trainer.cpp
)

# Training presets as data (train/presets.h): presets/NAME.json embedded as string literals, so a
# bare build folder trains; editing a file regenerates spa_presets.inc and rebuilds presets.cpp.
# The order here is the listing order of `spa train --list-presets`.
set(SPA_PRESETS tiny demo cpu paper)
set(SPA_PRESET_FILES "")
foreach(name IN LISTS SPA_PRESETS)
  list(APPEND SPA_PRESET_FILES ${PROJECT_SOURCE_DIR}/presets/${name}.json)
endforeach()
string(REPLACE ";" "," SPA_PRESET_NAMES "${SPA_PRESETS}")
set(SPA_PRESETS_INC ${CMAKE_CURRENT_BINARY_DIR}/generated/spa_presets.inc)
add_custom_command(OUTPUT ${SPA_PRESETS_INC}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SPA_PRESETS_INC} -DPRESET_DIR=${PROJECT_SOURCE_DIR}/presets
          -DNAMES=${SPA_PRESET_NAMES} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_presets.cmake
  DEPENDS ${SPA_PRESET_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_presets.cmake
  COMMENT "Embedding the training presets (presets/*.json)"
  VERBATIM)
# spa_core is defined in src/: a custom command's output reaches a target of another folder only
# through a custom target.
add_custom_target(spa_presets DEPENDS ${SPA_PRESETS_INC})
add_dependencies(spa_core spa_presets)
target_include_directories(spa_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# Installed beside the program too, to read (and copy into a --config of one's own).
install(FILES ${SPA_PRESET_FILES} DESTINATION share/spa/presets)
