cmake_minimum_required(VERSION 3.25)
project(mocap VERSION 0.1.0 LANGUAGES CXX)

# Build settings shared by every target.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MOCAP_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
option(MOCAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MOCAP_BUILD_TESTS "Build the test suite" ON)
option(MOCAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Warnings apply to our code only: third-party headers come in as system includes.
add_library(mocap_warnings INTERFACE)
target_compile_options(mocap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual)
if(MOCAP_NATIVE)
  add_compile_options(-march=native)
  # GCC 12 reports false "may be used uninitialized" and "array subscript partly outside array
  # bounds" warnings inside its own AVX-512 intrinsic headers when Eigen's fixed-size matrices
  # are inlined with them (GCC bugs 105593, 106199); the Release build without -march=native
  # and the sanitizer build still check our code for both.
  target_compile_options(mocap_warnings INTERFACE -Wno-maybe-uninitialized -Wno-array-bounds)
endif()
if(MOCAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio video aruco)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(LibXml2 REQUIRED)  # Qualisys .qca.txt import (capture/calibration_import)
find_package(TinyGLTF REQUIRED)
# MuJoCo: the physics engine the inverse dynamics are cross-checked with (tests only).
find_package(mujoco REQUIRED)

# Where the shipped assets live; the binary falls back to this folder when no path is given.
set(MOCAP_DATA_DIR "${PROJECT_SOURCE_DIR}/data")
set(MOCAP_CONFIG_DIR "${PROJECT_SOURCE_DIR}/configs")

# Modules in dependency order: each links only the ones before it.
add_subdirectory(core)
add_subdirectory(model)
add_subdirectory(capture)
add_subdirectory(tracking)
add_subdirectory(app)

if(MOCAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MOCAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
