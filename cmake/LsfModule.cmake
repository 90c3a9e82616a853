# Helpers that turn a folder of sources into a library or a test binary.
# Sources are globbed (CONFIGURE_DEPENDS) so adding a file needs no CMake edit.

# lsf_add_module(NAME dir [dir ...] [DEPS target ...])
function(lsf_add_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  set(srcs "")
  foreach(dir ${M_UNPARSED_ARGUMENTS})
    file(GLOB_RECURSE s CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
    list(APPEND srcs ${s})
  endforeach()
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
    if(M_DEPS)
      target_link_libraries(${name} PUBLIC ${M_DEPS})
    endif()
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${CMAKE_SOURCE_DIR})
    if(M_DEPS)
      target_link_libraries(${name} INTERFACE ${M_DEPS})
    endif()
  endif()
endfunction()

# Every folder tests/<name>/ holding *.cpp becomes the binary test_<name>. It links
# lsf_<name> when that module exists (tests/io -> lsf_io), else everything, so one
# module's tests build without the rest. The real-data folder is passed in.
set(LSF_CLI_TEST_DIRS apps sim)
function(lsf_add_tests)
  file(GLOB dirs LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/tests/*)
  set(binaries "")
  foreach(d ${dirs})
    get_filename_component(n ${d} NAME)
    if(NOT IS_DIRECTORY ${d} OR n STREQUAL "fuzz")
      continue()
    endif()
    file(GLOB_RECURSE s CONFIGURE_DEPENDS ${d}/*.cpp)
    if(NOT s)
      continue()
    endif()
    add_executable(test_${n} ${s})
    list(APPEND binaries test_${n})
    target_include_directories(test_${n} PRIVATE ${CMAKE_SOURCE_DIR})
    if(TARGET lsf_${n})
      set(under_test lsf_${n})
    else()
      set(under_test lsf_detectors)
    endif()
    target_link_libraries(test_${n} PRIVATE ${under_test} GTest::gtest GTest::gtest_main)
    # Folders whose tests run the built `lsf` command (LSF_BIN) rebuild it first.
    if(TARGET lsf AND n IN_LIST LSF_CLI_TEST_DIRS)
      add_dependencies(test_${n} lsf)
    endif()
    target_compile_definitions(test_${n} PRIVATE
        LSF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
        LSF_REAL_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data/real"
        LSF_BIN="${CMAKE_BINARY_DIR}/bin/lsf")
    gtest_discover_tests(test_${n} DISCOVERY_TIMEOUT 60
        # ctest runs two test processes at once on 2 cores: OpenMP threads must sleep, not
        # spin, while they wait, or oversubscription makes small-op tests 10-40x slower. One
        # variable only: gtest_discover_tests splits a list-valued ENVIRONMENT into separate
        # arguments, so a second entry never reached the tests (the source folder is compiled in).
        PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=passive")
  endforeach()
  # test_op_table lists the gradient checks of every other test binary (tests/op_table): it
  # builds them first and gets their names.
  if(TARGET test_op_table)
    list(REMOVE_ITEM binaries test_op_table)
    add_dependencies(test_op_table ${binaries})
    string(REPLACE ";" "," names "${binaries}")
    target_compile_definitions(test_op_table PRIVATE LSF_TEST_BINARIES="${names}"
        LSF_TEST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  endif()
endfunction()
