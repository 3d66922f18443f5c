# 3.22: Ubuntu 22.04's. What lmm uses of newer CMake: PROJECT_IS_TOP_LEVEL (3.21), string(JSON) (3.19).
cmake_minimum_required(VERSION 3.22)
# The release version lives in VERSION (the trainer reads the same file).
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/VERSION LMM_VERSION_STRING LIMIT_COUNT 1)
project(lmm VERSION ${LMM_VERSION_STRING} DESCRIPTION "Learned motion matching runtime" LANGUAGES CXX)

# Used from another project (add_subdirectory, FetchContent), lmm leaves its build type, flags
# and warnings alone: the defaults below apply only when lmm is the top-level project, and the
# targets ask for C++17 with target_compile_features.
if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
endif()

option(LMM_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(LMM_BUILD_BENCH "Build the Google Benchmark suite" ${PROJECT_IS_TOP_LEVEL})
option(LMM_BUILD_TOOLS "Build the lmm command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(LMM_BUILD_TRAINER "Generate the trainer's FlatBuffers Python module" ${PROJECT_IS_TOP_LEVEL})
option(LMM_WERROR "Treat compiler warnings as errors (lmm's own targets only)" ${PROJECT_IS_TOP_LEVEL})
if(PROJECT_IS_TOP_LEVEL)  # a parent project's BUILD_SHARED_LIBS is its own to set
  option(BUILD_SHARED_LIBS "Build lmm as a shared library" OFF)
endif()
option(LMM_NO_EXCEPTIONS "Build the library with -fno-exceptions -fno-rtti" OFF)
# Only the heap-free micro runtime (lmm_micro, include/lmm/micro.h): for microcontrollers, where
# the full library's containers, files and threads have no place. The bare-metal toolchains
# (toolchains/arm-none-eabi-*.cmake) set it, with the tests, tools and trainer off.
option(LMM_NO_HEAP "Build only the heap-free micro runtime (lmm_micro)" OFF)
set(LMM_SIMD "AUTO" CACHE STRING "SIMD kernels to compile: AUTO (every instruction set of the target) or NONE (scalar only)")
set_property(CACHE LMM_SIMD PROPERTY STRINGS AUTO NONE)
set(LMM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(LMM_FUZZ "Build the libFuzzer harness (clang; ./run fuzz)" OFF)

if(LMM_NO_HEAP)
  foreach(part TESTS BENCH TOOLS TRAINER)
    set(LMM_BUILD_${part} OFF)
  endforeach()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(LmmDependencies)
include(LmmLayouts)

if(LMM_SANITIZE)
  add_compile_options(-fsanitize=${LMM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${LMM_SANITIZE})
endif()
if(LMM_FUZZ)
  # Coverage for libFuzzer in everything the harness links; its main comes with the harness only.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

function(lmm_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow
                                             -Wnon-virtual-dtor -Wold-style-cast -Wcast-align>)
    if(LMM_WERROR)
      target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
    endif()
  endif()
endfunction()

# The C API's tests and header checks are C.
function(lmm_c_warnings target)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes>)
    if(LMM_WERROR)
      target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:C>:-Werror>)
    endif()
  endif()
endfunction()

add_subdirectory(lib)
if(LMM_BUILD_TOOLS OR LMM_BUILD_TESTS OR LMM_BUILD_BENCH)
  add_subdirectory(tools)
endif()
if(LMM_BUILD_TRAINER)
  add_subdirectory(train)
endif()
if(LMM_BUILD_TESTS)
  enable_language(C)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LMM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The bare-metal test firmware (./run cross cortex-m7): the golden vectors through lmm_micro under
# qemu-system-arm, when the toolchain says which board and the golden vectors are given.
if(LMM_NO_HEAP AND LMM_MICRO_BOARD)
  enable_testing()
  add_subdirectory(tests/micro)
endif()
if(EMSCRIPTEN)
  # The JS module and its tests under node (toolchains/wasm32-emscripten.cmake). Its CMake files go
  # to wasm-cmake/: the module's own folder, wasm/, holds only what a page serves.
  enable_language(C)
  enable_testing()
  add_subdirectory(wasm ${CMAKE_BINARY_DIR}/wasm-cmake)
endif()
