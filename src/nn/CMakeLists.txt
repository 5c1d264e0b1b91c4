# Sources of the 'nn' area (see docs/ARCHITECTURE.md).
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/positional_encoding.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/weight_norm_linear.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mlp.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hierarchical_softmax.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/delta_net.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/lbs_net.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/color_autoencoder.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/module_io.cpp
)
