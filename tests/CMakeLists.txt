find_package(GTest CONFIG QUIET)
if(NOT TARGET GTest::gtest_main)
  find_package(GTest QUIET)
endif()
if(NOT TARGET GTest::gtest_main)
  # Cross builds: build GoogleTest for the target from Debian's source package.
  if(EXISTS /usr/src/googletest/CMakeLists.txt)
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
    add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
    if(NOT TARGET GTest::gtest_main)
      add_library(GTest::gtest_main ALIAS gtest_main)
    endif()
  else()
    message(FATAL_ERROR "GoogleTest not found: install libgtest-dev (./run setup)")
  endif()
endif()
include(GoogleTest)

set(LMM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, torch and flatbuffers (the trainer's)")
set(LMM_GOLDEN_DIR ${CMAKE_BINARY_DIR}/golden)

add_executable(lmm_tests
  cpp/test_format.cpp
  cpp/test_reference.cpp
  cpp/test_kernels.cpp
  cpp/test_decompress.cpp
  cpp/test_golden.cpp
  cpp/test_int8.cpp
  cpp/test_matching.cpp
  cpp/test_layouts.cpp
  cpp/test_controller.cpp
  cpp/test_character.cpp
  cpp/test_search.cpp
  cpp/alloc_hook.cpp)
target_include_directories(lmm_tests PRIVATE cpp)
target_link_libraries(lmm_tests PRIVATE lmm::lmm lmm_writer GTest::gtest_main)
lmm_warnings(lmm_tests)

# The trainer writes the golden vectors the C++ tests read (Python -> C++ round trip).
add_test(NAME trainer_golden_vectors
         COMMAND ${LMM_PYTHON} -m lmm_train golden ${LMM_GOLDEN_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/train)
set_tests_properties(trainer_golden_vectors PROPERTIES
  FIXTURES_SETUP golden
  ENVIRONMENT "LMM_FBS_PY=${LMM_GENERATED_DIR}/python;OPENBLAS_NUM_THREADS=1")

gtest_discover_tests(lmm_tests
  DISCOVERY_MODE PRE_TEST
  PROPERTIES FIXTURES_REQUIRED golden ENVIRONMENT "LMM_GOLDEN_DIR=${LMM_GOLDEN_DIR}")

add_subdirectory(fuzz)

# The installed package works from another project (native builds only).
if(NOT CMAKE_CROSSCOMPILING)
  set(LMM_CONSUMER_DIR ${CMAKE_BINARY_DIR}/consumer)
  add_test(NAME install_and_consume
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                   -DWORK=${LMM_CONSUMER_DIR} -DMODEL=${LMM_GOLDEN_DIR}/int8_decompressor_59_512_338.lmm
                   -DCOMPILER=${CMAKE_CXX_COMPILER} -DSANITIZE=${LMM_SANITIZE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(install_and_consume PROPERTIES FIXTURES_REQUIRED golden)
endif()

# Every public header compiles on its own (and twice: its include guard works), with the
# project's warnings: one generated translation unit per header, built with the tests.
file(GLOB LMM_PUBLIC_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/lmm/*.h)
set(LMM_HEADER_CHECKS)
foreach(header ${LMM_PUBLIC_HEADERS})
  get_filename_component(name ${header} NAME_WE)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include \"lmm/${name}.h\"\n#include \"lmm/${name}.h\"\n")
  list(APPEND LMM_HEADER_CHECKS ${source})
endforeach()
add_library(lmm_header_check OBJECT ${LMM_HEADER_CHECKS})
target_include_directories(lmm_header_check PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_compile_features(lmm_header_check PRIVATE cxx_std_17)
lmm_warnings(lmm_header_check)
