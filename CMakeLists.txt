cmake_minimum_required(VERSION 3.25)
# C as well as C++: PCL's config finds VTK 9.1 for any module that uses PCL (VTK is an optional
# dependency of its io, surface and 2d components; features and registration need 2d), and
# VTK's config wants MPI::MPI_C.
project(pointfan VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the Python module links the static module libraries
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(PF_CCACHE ccache)
if(PF_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${PF_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${PF_CCACHE})
endif()

# The heavy modules can be left out (the asan preset builds the core and its tests only).
option(PF_WITH_REGISTRATION "Build registration/ (PCL, OpenCV)" ON)
option(PF_WITH_BASELINES "Build baselines/ (CGAL, PCL, Open3D)" ON)
option(PF_WITH_EVAL "Build eval/ (Embree, OpenCV)" ON)
option(PF_WITH_PYTHON "Build the pybind11 module" ON)
option(PF_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PF_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(PF_BUILD_FUZZ "Build the libFuzzer targets (clang; the fuzz preset)" OFF)

# Where the default data is looked up when PF_DATA_DIR is not set at run time.
set(PF_DEFAULT_DATA_DIR "${CMAKE_SOURCE_DIR}/data" CACHE PATH "Default data (CGAL demo data unpacked by scripts/setup)")
set(PF_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Stanford scans used by tests and benchmarks")

# Core dependencies. Eigen first, in CONFIG mode: Open3D's config needs the Eigen3::Eigen target.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
# Under thread sanitizer TBB must be instrumented too, or its scheduler's synchronisation is
# invisible and every parallel loop reports races: scripts/tsan builds one into build/deps.
if(CMAKE_CXX_FLAGS MATCHES "sanitize=thread" AND NOT EXISTS "${TBB_DIR}/TBBConfig.cmake")
  message(FATAL_ERROR "thread sanitizer: TBB_DIR=${TBB_DIR} holds no instrumented oneTBB; "
                      "run scripts/tsan, which builds it")
endif()
find_package(TBB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Warnings for our own targets only.
add_library(pointfan_warnings INTERFACE)
target_compile_options(pointfan_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)

add_subdirectory(pointcloud)
if(PF_WITH_REGISTRATION)
  add_subdirectory(registration)
endif()
if(PF_WITH_BASELINES)
  add_subdirectory(baselines)
endif()
if(PF_WITH_EVAL)
  add_subdirectory(eval)
endif()
add_subdirectory(apps/pointfan)
if(PF_WITH_PYTHON)
  add_subdirectory(python)
endif()

if(PF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# Benchmarks are not part of `all` (their CGAL, PCL and Open3D peers would double the build
# that CI times): scripts/bench builds them by name (target `benchmarks`).
if(PF_BUILD_BENCH)
  add_subdirectory(bench EXCLUDE_FROM_ALL)
endif()
if(PF_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
