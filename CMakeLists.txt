# lsf3d — CPU LiDAR 3D object detection (SECOND, SECOND-IoU, PV-RCNN, LSF).
# CMake is the build truth; the Makefile only wraps it. Dependencies flow one way:
#   lib (core engine) -> nn -> detectors -> apps.  Each folder below lib/ is its own
# static library (lsf_<folder>) so a module links only what it uses.
cmake_minimum_required(VERSION 3.18)
project(lsf3d VERSION 0.1.0 LANGUAGES C CXX)

option(LSF_NATIVE     "Build with -march=native (off: generic x86-64-v2)" ON)
option(LSF_WITH_OPENMP "Use OpenMP"                                       ON)
option(LSF_WITH_ONEDNN "Use oneDNN for dense conv/matmul"                 ON)
option(LSF_BUILD_TESTS "Build the GoogleTest suite"                       ON)
option(LSF_SANITIZE   "Build with AddressSanitizer + UBSan"               OFF)
option(LSF_BUILD_APPS "Build the lsf command (needs yaml-cpp, libpng)"    ON)
option(LSF_FUZZ       "Build libFuzzer targets (needs clang)"             OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(LSF_NATIVE)
  add_compile_options(-march=native)
else()
  add_compile_options(-march=x86-64-v2 -mtune=generic)
endif()
if(LSF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
if(LSF_WITH_OPENMP)
  find_package(OpenMP REQUIRED)
endif()
if(LSF_WITH_ONEDNN)
  find_package(dnnl REQUIRED)
endif()
find_package(ZLIB REQUIRED)  # crc32 only: checkpoint records (nn) and PNG chunks (lib/sim)

include(cmake/LsfModule.cmake)

# ---- lib/: the engine (no yaml-cpp, no libpng; zlib for lib/sim's PNG chunk CRCs) ----
lsf_add_module(lsf_core     lib/core lib/autograd lib/ops lib/kernels)
target_link_libraries(lsf_core PUBLIC Eigen3::Eigen)
if(LSF_WITH_OPENMP)
  target_link_libraries(lsf_core PUBLIC OpenMP::OpenMP_CXX)
endif()
if(LSF_WITH_ONEDNN)
  target_link_libraries(lsf_core PUBLIC DNNL::dnnl)
  target_compile_definitions(lsf_core PUBLIC LSF_WITH_ONEDNN=1)
endif()
lsf_add_module(lsf_geometry lib/geometry DEPS lsf_core)
lsf_add_module(lsf_io       lib/io       DEPS lsf_core lsf_geometry)
lsf_add_module(lsf_eval     lib/eval     DEPS lsf_core lsf_geometry lsf_io)
lsf_add_module(lsf_sparse   lib/sparse   DEPS lsf_core)
lsf_add_module(lsf_beams    lib/beams    DEPS lsf_core)
lsf_add_module(lsf_sim      lib/sim      DEPS lsf_core lsf_geometry lsf_io lsf_beams)
target_link_libraries(lsf_sim PRIVATE ZLIB::ZLIB)
lsf_add_module(lsf_augment  lib/augment  DEPS lsf_core lsf_geometry lsf_io lsf_beams)
lsf_add_module(lsf_point    lib/point    DEPS lsf_core)
# Point ops: distance sums exactly as OpenPCDet writes them in the reference and the AVX path alike.
target_compile_options(lsf_point PRIVATE -ffp-contract=off)
add_library(lsf_lib INTERFACE)
target_link_libraries(lsf_lib INTERFACE lsf_core lsf_geometry lsf_io lsf_eval lsf_sparse lsf_beams
                                        lsf_sim lsf_augment lsf_point)

# ---- nn/ and detectors/ (detectors read OpenPCDet YAML configs: yaml-cpp from here up) ----
find_package(yaml-cpp REQUIRED)
lsf_add_module(lsf_nn        nn        DEPS lsf_core)
target_link_libraries(lsf_nn PRIVATE ZLIB::ZLIB)
lsf_add_module(lsf_detectors detectors DEPS lsf_nn lsf_lib yaml-cpp)

# ---- apps/: the one `lsf` program ----
if(LSF_BUILD_APPS)
  find_package(PNG REQUIRED)
  # cairo: the text and lines of the experiment figures (apps/experiment/plots.h, docs/experiments.md).
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
  file(GLOB_RECURSE LSF_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cpp)
  # apps/experiment/ is a library of its own (lsf_apps) so tests/apps can call the scheduler, tables
  # and plots directly.
  file(GLOB_RECURSE LSF_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/experiment/*.cpp)
  list(REMOVE_ITEM LSF_APP_SOURCES ${LSF_EXPERIMENT_SOURCES})
  add_library(lsf_apps STATIC ${LSF_EXPERIMENT_SOURCES})
  target_include_directories(lsf_apps PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(lsf_apps PUBLIC lsf_detectors yaml-cpp PkgConfig::CAIRO)
  target_compile_definitions(lsf_apps PRIVATE LSF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_executable(lsf ${LSF_APP_SOURCES})
  target_include_directories(lsf PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(lsf PRIVATE lsf_apps lsf_detectors yaml-cpp PNG::PNG)
  target_compile_definitions(lsf PRIVATE LSF_VERSION="${PROJECT_VERSION}"
                                         LSF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  install(TARGETS lsf RUNTIME DESTINATION bin)
endif()

install(DIRECTORY lib/ nn/ detectors/ DESTINATION include/lsf3d FILES_MATCHING PATTERN "*.h")
install(DIRECTORY data/ DESTINATION share/lsf3d)

# ---- tests/: one GoogleTest binary per folder (tests/<name>/*.cpp -> test_<name>) ----
if(LSF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  lsf_add_tests()
endif()

if(LSF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
