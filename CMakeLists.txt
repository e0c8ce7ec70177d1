cmake_minimum_required(VERSION 3.22)
project(dlvins VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DLVINS_BUILD_TESTS "Build the test suite" ON)
option(DLVINS_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(DLVINS_WERROR "Treat warnings in dlvins's own code as errors" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/dlvins_helpers.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d video features2d)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres 2 REQUIRED)
# ROS 1 bags: Debian's librosbag-storage-dev and its serialization libraries, liblz4, libbz2
include(cmake/dlvins_ros1.cmake)
# LibTorch: Debian's libtorch-dev (CPU), or any LibTorch (CUDA too) through -DTorch_DIR=...
find_package(Torch REQUIRED CONFIG)
# OpenMP for dnn/: ATen's at::parallel_for is a header template that splits work with
# `#pragma omp parallel` when LibTorch is built on OpenMP (Debian's is): compiled without
# -fopenmp, every parallel_for of our own kernels would run on one thread.
find_package(OpenMP COMPONENTS CXX)
# oneDNN's own API (libdnnl-dev: the library Debian's LibTorch runs its CPU convolutions on) for
# Winograd convolutions and fused graphs in SuperPoint and XFeat. Optional: when it is absent, or
# its CMake config fails (it hard-requires OpenCL headers, ocl-icd-opencl-dev), the build goes on
# without it.
option(DLVINS_WITH_ONEDNN "Use oneDNN's own API when it is found" ON)
dlvins_optional_config_package(dnnl OPTION DLVINS_WITH_ONEDNN)
if(dnnl_FOUND)
  message(STATUS "dlvins: oneDNN ${dnnl_VERSION} found (SuperPoint and XFeat on oneDNN graphs)")
else()
  message(STATUS "dlvins: building without oneDNN (${dnnl_WHY_NOT}); SuperPoint and XFeat run on LibTorch's convolutions")
endif()

# Warnings for our own targets only (third-party headers are included as SYSTEM).
add_library(dlvins_warnings INTERFACE)
target_compile_options(dlvins_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                                 $<$<BOOL:${DLVINS_WERROR}>:-Werror>)

add_subdirectory(src/dlvins)
add_subdirectory(apps/dlvins)

if(DLVINS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

if(DLVINS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
