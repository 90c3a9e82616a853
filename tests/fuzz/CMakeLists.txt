# libFuzzer targets for the lib/io readers, the detector config reader and the checkpoint reader (configure with -DLSF_FUZZ=ON and
# CMAKE_CXX_COMPILER=clang++; needs clang-14 and libclang-rt-14-dev). tools/run_fuzzers.sh builds
# them in build-fuzz and runs each for a fixed time budget from tests/fuzz/corpus/<reader>/.
# The parsers are compiled here from their sources with fuzzer + ASan + UBSan instrumentation,
# so the rest of the engine is not needed (the config reader links the system yaml-cpp).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LSF_FUZZ needs clang++ (libFuzzer): cmake -DCMAKE_CXX_COMPILER=clang++ -DLSF_FUZZ=ON")
endif()

set(LSF_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
add_library(lsf_io_fuzz STATIC
    ${CMAKE_SOURCE_DIR}/lib/core/check.cpp
    ${CMAKE_SOURCE_DIR}/lib/geometry/transforms.cpp
    ${CMAKE_SOURCE_DIR}/lib/io/io_util.cpp
    ${CMAKE_SOURCE_DIR}/lib/io/point_cloud.cpp
    ${CMAKE_SOURCE_DIR}/lib/io/pcd.cpp
    ${CMAKE_SOURCE_DIR}/lib/io/ply.cpp
    ${CMAKE_SOURCE_DIR}/lib/io/kitti.cpp)
target_include_directories(lsf_io_fuzz PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(lsf_io_fuzz PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                                           -fno-omit-frame-pointer -g -O1)

# The config reader (YAML -> DetectorConfig + validate_config) and the checkpoint reader.
# validate_config checks the LSF section's candidate names with detectors/lsf/views.cpp, which
# brings lib/beams, lib/augment, lib/geometry and lib/io, and the grid geometry with
# lib/sparse/grid_info.cpp, lib/sparse/kernel_map.cpp + coord_hash.cpp (spconv's output-size rule) and
# detectors/backbones_3d/spconv_geometry.cpp (VoxelBackBone8x's strides); none needs the tensor engine.
file(GLOB LSF_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/detectors/config/*.cpp
     ${CMAKE_SOURCE_DIR}/lib/beams/*.cpp ${CMAKE_SOURCE_DIR}/lib/augment/*.cpp
     ${CMAKE_SOURCE_DIR}/lib/geometry/*.cpp ${CMAKE_SOURCE_DIR}/lib/io/*.cpp)
add_library(lsf_config_fuzz STATIC ${CMAKE_SOURCE_DIR}/lib/core/check.cpp ${CMAKE_SOURCE_DIR}/lib/core/rng.cpp
                                   ${CMAKE_SOURCE_DIR}/lib/sparse/grid_info.cpp
                                   ${CMAKE_SOURCE_DIR}/lib/sparse/kernel_map.cpp ${CMAKE_SOURCE_DIR}/lib/sparse/coord_hash.cpp
                                   ${CMAKE_SOURCE_DIR}/detectors/backbones_3d/spconv_geometry.cpp
                                   ${CMAKE_SOURCE_DIR}/detectors/lsf/views.cpp ${LSF_CONFIG_SOURCES})
target_include_directories(lsf_config_fuzz PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lsf_config_fuzz PUBLIC yaml-cpp)
add_library(lsf_ckpt_fuzz STATIC
    ${CMAKE_SOURCE_DIR}/lib/core/check.cpp
    ${CMAKE_SOURCE_DIR}/lib/core/allocator.cpp
    ${CMAKE_SOURCE_DIR}/lib/core/tensor.cpp
    ${CMAKE_SOURCE_DIR}/nn/checkpoint_format.cpp)
target_include_directories(lsf_ckpt_fuzz PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lsf_ckpt_fuzz PUBLIC ZLIB::ZLIB)  # the record CRC-32
foreach(l lsf_config_fuzz lsf_ckpt_fuzz)
  target_compile_options(${l} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                                      -fno-omit-frame-pointer -g -O1)
endforeach()

set(LSF_FUZZ_IO_TARGETS fuzz_points_bin fuzz_nuscenes_bin fuzz_pcd fuzz_ply fuzz_kitti_label fuzz_kitti_calib
                        fuzz_image_set)
set(LSF_FUZZ_TARGETS ${LSF_FUZZ_IO_TARGETS} fuzz_config fuzz_checkpoint)
foreach(t ${LSF_FUZZ_TARGETS})
  add_executable(${t} ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
  if(t STREQUAL "fuzz_config")
    target_link_libraries(${t} PRIVATE lsf_config_fuzz)
  elseif(t STREQUAL "fuzz_checkpoint")
    target_link_libraries(${t} PRIVATE lsf_ckpt_fuzz)
  else()
    target_link_libraries(${t} PRIVATE lsf_io_fuzz)
  endif()
  target_compile_options(${t} PRIVATE ${LSF_FUZZ_FLAGS})
  target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_custom_target(fuzzers DEPENDS ${LSF_FUZZ_TARGETS})
