# Header-only dependencies from the system (Debian's libxsimd-dev and libflatbuffers-dev), and
# the host flatc. find_package first; in cross builds, where the target sysroot has no copy of
# the headers, fall back to the host's headers (they are portable) and the host flatc.

# In a cross build the host's header trees are used through links to just those trees in the build
# folder: `-isystem /usr/include` would also put the host's C library headers in front of the
# target's (the MinGW build then fails inside glibc's <stdint.h>).
function(lmm_host_header_tree out_var found_dir tree)
  if(CMAKE_CROSSCOMPILING)
    set(dir ${PROJECT_BINARY_DIR}/host-include)
    file(MAKE_DIRECTORY ${dir})
    file(CREATE_LINK ${found_dir}/${tree} ${dir}/${tree} SYMBOLIC)
    set(${out_var} ${dir} PARENT_SCOPE)
  else()
    set(${out_var} ${found_dir} PARENT_SCOPE)
  endif()
endfunction()

find_package(xsimd CONFIG QUIET)
if(TARGET xsimd)
  # Debian's xsimd 8.1 config links a nonexistent xtl library: take only its include
  # directories, leaving the xsimd target (which a parent project may use) as it is.
  get_target_property(LMM_XSIMD_INCLUDE_DIR xsimd INTERFACE_INCLUDE_DIRECTORIES)
  add_library(lmm_xsimd INTERFACE)
  target_include_directories(lmm_xsimd SYSTEM INTERFACE ${LMM_XSIMD_INCLUDE_DIR})
else()
  find_path(LMM_XSIMD_INCLUDE_DIR xsimd/xsimd.hpp NO_CMAKE_FIND_ROOT_PATH PATHS /usr/include /usr/local/include)
  if(NOT LMM_XSIMD_INCLUDE_DIR)
    message(FATAL_ERROR "xsimd headers not found: install libxsimd-dev (./run setup)")
  endif()
  lmm_host_header_tree(xsimd_include ${LMM_XSIMD_INCLUDE_DIR} xsimd)
  add_library(lmm_xsimd INTERFACE)
  target_include_directories(lmm_xsimd SYSTEM INTERFACE ${xsimd_include})
endif()

find_path(LMM_FLATBUFFERS_INCLUDE_DIR flatbuffers/flatbuffers.h)
if(NOT LMM_FLATBUFFERS_INCLUDE_DIR)
  find_path(LMM_FLATBUFFERS_INCLUDE_DIR flatbuffers/flatbuffers.h NO_CMAKE_FIND_ROOT_PATH
            PATHS /usr/include /usr/local/include)
endif()
if(NOT LMM_FLATBUFFERS_INCLUDE_DIR)
  message(FATAL_ERROR "FlatBuffers headers not found: install libflatbuffers-dev (./run setup)")
endif()
lmm_host_header_tree(flatbuffers_include ${LMM_FLATBUFFERS_INCLUDE_DIR} flatbuffers)
add_library(lmm_flatbuffers INTERFACE)
target_include_directories(lmm_flatbuffers SYSTEM INTERFACE ${flatbuffers_include})

find_program(LMM_FLATC flatc NO_CMAKE_FIND_ROOT_PATH)
if(NOT LMM_FLATC)
  message(FATAL_ERROR "flatc not found: install flatbuffers-compiler (./run setup)")
endif()

set(LMM_SCHEMA ${PROJECT_SOURCE_DIR}/schemas/lmm.fbs)
set(LMM_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)
