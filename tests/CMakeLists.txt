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
  cpp/test_engine.cpp
  cpp/test_files.cpp
  cpp/test_micro.cpp
  cpp/alloc_hook.cpp)
target_include_directories(lmm_tests PRIVATE cpp)
target_link_libraries(lmm_tests PRIVATE lmm::internal lmm_writer GTest::gtest_main)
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

# The installed package works from another project (native builds only): examples/consumer, its
# C++ and C programs, against a static and a shared install (tests/install_consumer.cmake).
if(NOT CMAKE_CROSSCOMPILING)
  set(LMM_CONSUMER_MODELS ${LMM_GOLDEN_DIR}/int8_decompressor_59_512_338.lmm ${CMAKE_BINARY_DIR}/c_api/db.lmm)
  # This build's own kind (BUILD_SHARED_LIBS) is installed as it is; the other is built from these
  # sources.
  if(BUILD_SHARED_LIBS)
    set(LMM_THIS_KIND shared)
  else()
    set(LMM_THIS_KIND static)
  endif()
  foreach(kind static shared)
    set(build "")
    if(kind STREQUAL LMM_THIS_KIND)
      set(build ${CMAKE_BINARY_DIR})
    elseif(LMM_SANITIZE)
      continue()  # the sanitizer builds check their own package; the other kind would be built plain
    endif()
    add_test(NAME install_${kind}_and_consume
             COMMAND ${CMAKE_COMMAND} -DKIND=${kind} -DBUILD=${build} -DLMM_SOURCE=${PROJECT_SOURCE_DIR}
                     -DEXAMPLE=${PROJECT_SOURCE_DIR}/examples/consumer -DWORK=${CMAKE_BINARY_DIR}/consumer_${kind}
                     "-DMODELS=${LMM_CONSUMER_MODELS}" -DVERSION=${PROJECT_VERSION} -DNM=${CMAKE_NM}
                     -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DC_COMPILER=${CMAKE_C_COMPILER} -DSANITIZE=${LMM_SANITIZE}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
    set_tests_properties(install_${kind}_and_consume PROPERTIES FIXTURES_REQUIRED "golden;c_api_model")
  endforeach()
  # lmm inside an engine's build, without exceptions or RTTI, leaving the engine's settings alone.
  if(NOT LMM_SANITIZE)
    add_test(NAME subproject_without_exceptions
             COMMAND ${CMAKE_COMMAND} -DLMM_SOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_BINARY_DIR}/subproject
                     -DMODEL=${CMAKE_BINARY_DIR}/c_api/db.lmm -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                     -DC_COMPILER=${CMAKE_C_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/subproject.cmake)
    set_tests_properties(subproject_without_exceptions PROPERTIES FIXTURES_REQUIRED c_api_model)
  endif()
endif()

# CMakePresets.json parses (cmake reads it whole: a broken preset breaks every one).
add_test(NAME cmake_presets COMMAND ${CMAKE_COMMAND} --list-presets=all WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cmake_presets PROPERTIES PASS_REGULAR_EXPRESSION "\"cross-mingw\"")

# Every public header compiles on its own (and twice: its include guard works), with the
# project's warnings: one generated translation unit per header, built with the tests. The C
# API's header (and the version header it includes) also compiles as C11.
file(GLOB LMM_PUBLIC_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/lmm/*.h)
list(APPEND LMM_PUBLIC_HEADERS version.h)  # generated into the build folder
set(LMM_HEADER_CHECKS)
foreach(header ${LMM_PUBLIC_HEADERS})
  get_filename_component(name ${header} NAME_WE)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include \"lmm/${name}.h\"\n#include \"lmm/${name}.h\"\n")
  list(APPEND LMM_HEADER_CHECKS ${source})
endforeach()
foreach(name lmm_c version export)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}_c11.c)
  # (ISO C wants a translation unit to declare something.)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include \"lmm/${name}.h\"\n#include \"lmm/${name}.h\"\ntypedef int lmm_header_check_${name};\n")
  list(APPEND LMM_HEADER_CHECKS ${source})
endforeach()
add_library(lmm_header_check OBJECT ${LMM_HEADER_CHECKS})
target_include_directories(lmm_header_check PRIVATE $<TARGET_PROPERTY:lmm,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_features(lmm_header_check PRIVATE cxx_std_17)
set_target_properties(lmm_header_check PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
lmm_warnings(lmm_header_check)
lmm_c_warnings(lmm_header_check)

# The C API from a C11 program, linked to the library an engine gets (lmm, not lmm_internal):
# what it calls must be exported.
set(LMM_C_API_DIR ${CMAKE_BINARY_DIR}/c_api)
add_executable(test_c_api c/test_c_api.c)
target_link_libraries(test_c_api PRIVATE lmm::lmm)
set_target_properties(test_c_api PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
lmm_c_warnings(test_c_api)
if(NOT WIN32)
  target_link_libraries(test_c_api PRIVATE m)
endif()
add_test(NAME c_api_model
         COMMAND ${LMM_PYTHON} -m lmm_train random-model ${LMM_C_API_DIR}/db.lmm --frames 90 --with-y --joints 6 --z 8
                 --hidden 32
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/train)
set_tests_properties(c_api_model PROPERTIES FIXTURES_SETUP c_api_model
                     ENVIRONMENT "LMM_FBS_PY=${LMM_GENERATED_DIR}/python;OPENBLAS_NUM_THREADS=1")
add_test(NAME c_api COMMAND test_c_api ${LMM_C_API_DIR}/db.lmm ${LMM_GOLDEN_DIR}/int8_stepper_32_40_24_32.lmm
                            ${LMM_GOLDEN_DIR}/int8_projector_27_36_20_28_34.lmm)
set_tests_properties(c_api PROPERTIES FIXTURES_REQUIRED "golden;c_api_model")

# A file name outside ASCII (and outside any Windows ANSI code page) reaches the tool intact: on
# Windows (the MinGW build, under Wine) the tool reads its command line as UTF-16.
set(LMM_UNICODE_MODEL "${LMM_C_API_DIR}/модель-模型.lmm")
add_test(NAME tool_unicode_name_copy COMMAND ${CMAKE_COMMAND} -E copy ${LMM_C_API_DIR}/db.lmm ${LMM_UNICODE_MODEL})
set_tests_properties(tool_unicode_name_copy PROPERTIES FIXTURES_REQUIRED c_api_model FIXTURES_SETUP unicode_model)
add_test(NAME tool_unicode_name COMMAND lmm_tool info ${LMM_UNICODE_MODEL})
set_tests_properties(tool_unicode_name PROPERTIES FIXTURES_REQUIRED unicode_model ENVIRONMENT "LANG=C.UTF-8"
                                                  PASS_REGULAR_EXPRESSION "format version 1")
