# The Python module `spa` (issue #19): numpy in, numpy out, over spa_core. One file per concept;
# module.cpp puts them together. Built into ${CMAKE_BINARY_DIR}/python (PYTHONPATH=build/python),
# installed by `cmake --install build --component python`.
# Python3 and pybind11 are found by the top-level CMakeLists.txt (which makes the build PIC).
# NO_EXTRAS: no LTO and no strip (the link of a LibTorch-sized module is slow enough).
pybind11_add_module(spa_python MODULE NO_EXTRAS
  module.cpp
  convert.cpp
  errors.cpp
  body_model.cpp
  params.cpp
  io.cpp
  avatar.cpp
  evaluate.cpp
  render.cpp
  train.cpp
)
target_link_libraries(spa_python PRIVATE spa_core)
target_compile_options(spa_python PRIVATE -Wall -Wextra -Wno-unused-parameter)
# spa_core's symbols stay inside the module (not exported to other extensions).
target_link_options(spa_python PRIVATE -Wl,--exclude-libs,ALL)
set_target_properties(spa_python PROPERTIES OUTPUT_NAME spa
                                            LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python
                                            CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
if(SPA_USE_PCH)
  target_precompile_headers(spa_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pch.h)
endif()

set(SPA_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install build --component python` puts the module (under the prefix)")
install(TARGETS spa_python LIBRARY DESTINATION ${SPA_PYTHON_INSTALL_DIR} COMPONENT python EXCLUDE_FROM_ALL)
