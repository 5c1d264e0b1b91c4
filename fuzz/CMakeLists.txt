# libFuzzer targets for the file parsers (npy, npz, pickle, ply, obj). They compile only the io
# and core sources that do not need LibTorch, so they build in seconds with clang:
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
#   ./build-fuzz/fuzz_npz fuzz/corpus/npz -max_total_time=120
# The main project includes this folder with -DSPA_BUILD_FUZZERS=ON (then CXX must be clang++).
cmake_minimum_required(VERSION 3.22)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(spa_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(ZLIB REQUIRED)
  find_package(fmt REQUIRED)
  find_package(spdlog REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SPA_LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)  # npz reading, as in the main project
  find_path(STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
  set(SPA_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
else()
  set(SPA_ROOT ${PROJECT_SOURCE_DIR})
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "The fuzzers need clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(SPA_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
include(${SPA_ROOT}/src/io/torch_free_sources.cmake)
add_library(spa_io_fuzz STATIC ${SPA_TORCH_FREE_IO_SOURCES})
target_include_directories(spa_io_fuzz PUBLIC ${SPA_TORCH_FREE_IO_INCLUDES})
target_compile_options(spa_io_fuzz PUBLIC ${SPA_FUZZ_FLAGS})
target_link_libraries(spa_io_fuzz PUBLIC Eigen3::Eigen ZLIB::ZLIB PkgConfig::SPA_LIBDEFLATE fmt::fmt spdlog::spdlog)
target_link_options(spa_io_fuzz PUBLIC -fsanitize=address,undefined)

foreach(t npy npz pickle ply obj image)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE spa_io_fuzz)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
