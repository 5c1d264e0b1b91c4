# Sources of the 'train' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_coupling.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_skinning_fit.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/garment_prior.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/loss_log.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/loss_plot.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/point_metrics.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/train_options.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/trainer.cpp
)
