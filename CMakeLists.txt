cmake_minimum_required(VERSION 3.22)
project(spa VERSION 0.2.0 LANGUAGES CXX)  # the one place: spa --version, spa.__version__, avatar.json, glTF generator

# Semantic-Preserved Point-based Human Avatar: core library + CLI + tests + benchmarks.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPA_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(SPA_USE_PCH "Precompile the LibTorch headers" ON)
option(SPA_WITH_OPEN3D "Build the Open3D plugin (reference mesher 'open3d', Open3D benchmark rows)" ON)
option(SPA_PYTHON "Build the Python module spa (python/; off when pybind11-dev or python3-dev is missing)" ON)

# Every dependency is a Debian package (scripts/setup.sh installs them); nothing is downloaded.
find_package(Torch REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(ZLIB REQUIRED)        # npz writing (streaming deflate)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SPA_LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)  # npz reading: inflate, CRC-32
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
if(SPA_WITH_OPEN3D)
  find_package(Open3D REQUIRED)  # linked into the plugin libspa_open3d.so only (src/plugins)
endif()
find_package(embree 3 REQUIRED)
find_package(lemon REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(SPA_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)   # spa view's HTTP server
find_package(OpenSSL REQUIRED COMPONENTS Crypto)                      # SHA-256 of the CSP's script hashes
# ATen's at::parallel_for is a header template: spa's own loops are parallel only when compiled
# with OpenMP (the runtime LibTorch uses, libgomp).
find_package(OpenMP REQUIRED)
find_path(STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)

# Debian's Python: the tests' real producer/consumer of .npy/.npz/.pkl files (with numpy), and the
# interpreter the Python module is built for.
find_program(SPA_PYTHON_EXECUTABLE NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SPA_PYTHON)
  if(SPA_PYTHON_EXECUTABLE)
    set(Python3_EXECUTABLE ${SPA_PYTHON_EXECUTABLE})  # Debian's /usr/bin/python3, not one on PATH
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)  # after Python3: pybind11 then builds for that interpreter
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    # The module links the static spa_core into a shared object: its objects (thread-locals
    # included) must be position-independent. Executables compile with -fPIC too (CMake would
    # give them -fPIE), so that they can reuse spa_core's precompiled header (gcc refuses a PCH
    # built with other PIC/PIE flags: -Winvalid-pch, and compiles without it).
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    set(CMAKE_CXX_COMPILE_OPTIONS_PIE ${CMAKE_CXX_COMPILE_OPTIONS_PIC})
  else()
    message(STATUS "spa: Python module not built (needs python3-dev and pybind11-dev; scripts/setup.sh installs them)")
    set(SPA_PYTHON OFF)
  endif()
endif()

add_subdirectory(src)
add_subdirectory(bench)
add_subdirectory(apps)
if(SPA_PYTHON)
  add_subdirectory(python)
endif()

if(SPA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(SPA_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
