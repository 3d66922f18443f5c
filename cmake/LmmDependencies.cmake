# Header-only dependencies from the system (Debian's libxsimd-dev and libflatbuffers-dev), and
# the host flatc. find_package first; in cross builds, where the target sysroot has no copy of
# the headers, fall back to the host's headers (they are portable) and the host flatc.

find_package(xsimd CONFIG QUIET)
if(TARGET xsimd)
  # Debian's xsimd 8.1 config links a nonexistent xtl library.
  if(NOT TARGET xtl)
    set_target_properties(xsimd PROPERTIES INTERFACE_LINK_LIBRARIES "")
  endif()
  add_library(lmm_xsimd INTERFACE)
  target_link_libraries(lmm_xsimd INTERFACE xsimd)
else()
  find_path(LMM_XSIMD_INCLUDE_DIR xsimd/xsimd.hpp NO_CMAKE_FIND_ROOT_PATH PATHS /usr/include /usr/local/include)
  if(NOT LMM_XSIMD_INCLUDE_DIR)
    message(FATAL_ERROR "xsimd headers not found: install libxsimd-dev (./run setup)")
  endif()
  add_library(lmm_xsimd INTERFACE)
  target_include_directories(lmm_xsimd SYSTEM INTERFACE ${LMM_XSIMD_INCLUDE_DIR})
endif()

find_path(LMM_FLATBUFFERS_INCLUDE_DIR flatbuffers/flatbuffers.h)
if(NOT LMM_FLATBUFFERS_INCLUDE_DIR)
  find_path(LMM_FLATBUFFERS_INCLUDE_DIR flatbuffers/flatbuffers.h NO_CMAKE_FIND_ROOT_PATH
            PATHS /usr/include /usr/local/include)
endif()
if(NOT LMM_FLATBUFFERS_INCLUDE_DIR)
  message(FATAL_ERROR "FlatBuffers headers not found: install libflatbuffers-dev (./run setup)")
endif()
add_library(lmm_flatbuffers INTERFACE)
target_include_directories(lmm_flatbuffers SYSTEM INTERFACE ${LMM_FLATBUFFERS_INCLUDE_DIR})

find_program(LMM_FLATC flatc NO_CMAKE_FIND_ROOT_PATH)
if(NOT LMM_FLATC)
  message(FATAL_ERROR "flatc not found: install flatbuffers-compiler (./run setup)")
endif()

set(LMM_SCHEMA ${PROJECT_SOURCE_DIR}/schemas/lmm.fbs)
set(LMM_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)
