# Sources of the 'synth' area (see docs/ARCHITECTURE.md): everything that makes synthetic data
# (body model, garments, motions, atlases, subjects, capture-like scans, analytic test shapes,
# thin shells). Only apps, bench and tests use it.
target_sources(spa_core PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/analytic_shapes.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/atlas.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/clothing.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pose_sequence.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/refine_mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/scan_capture.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model_skeleton.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model_surface.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model_weights.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model_blendshapes.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_model_hands.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_subject.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/thin_shells.cpp
)
