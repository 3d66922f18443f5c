add_custom_command(
  OUTPUT ${LMM_GENERATED_DIR}/lmm_generated.h
  COMMAND ${LMM_FLATC} --cpp -o ${LMM_GENERATED_DIR} ${LMM_SCHEMA}
  DEPENDS ${LMM_SCHEMA}
  COMMENT "flatc: generating the C++ reader for schemas/lmm.fbs")
add_custom_target(lmm_schema_cpp DEPENDS ${LMM_GENERATED_DIR}/lmm_generated.h)

add_library(lmm STATIC
  format/load.cpp
  format/validate.cpp
  format/keys.cpp
  format/corrections.cpp
  format/pack.cpp
  format/reference.cpp
  format/inspect.cpp
  kernels/dispatch.cpp
  network.cpp
  decompress.cpp
  matching.cpp
  matching/matcher.cpp
  matching/controller.cpp
  matching/inertialize.cpp
  matching/character.cpp
  matching/search.cpp
  pose/pose.cpp)
add_library(lmm::lmm ALIAS lmm)
add_dependencies(lmm lmm_schema_cpp)
target_include_directories(lmm
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lmm SYSTEM PRIVATE ${LMM_GENERATED_DIR})
target_link_libraries(lmm PRIVATE $<BUILD_INTERFACE:lmm_xsimd> $<BUILD_INTERFACE:lmm_flatbuffers>)
target_compile_features(lmm PUBLIC cxx_std_17)
# The int8 arithmetic is defined with separate roundings of products and sums: never let the
# compiler fuse them behind our back (explicit FMAs stay FMAs).
target_compile_options(lmm PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
set_target_properties(lmm PROPERTIES POSITION_INDEPENDENT_CODE ON)
lmm_warnings(lmm)

# One translation unit per instruction set, each with its own flags: one row per kernels_<tu>.cpp,
#   "tu  macro  processors  flags..."
# tu: the file suffix; macro: defined when it is built (the `have` column of kernels/paths.def);
# processors: which LMM_PROCESSORS_<name> regex CMAKE_SYSTEM_PROCESSOR must match; flags: its
# compile options. With LMM_SIMD=NONE only the rows for `any` processor are built.
set(LMM_PROCESSORS_any ".*")
set(LMM_PROCESSORS_x86 "^(x86_64|AMD64|amd64|i[3-6]86)$")
set(LMM_PROCESSORS_aarch64 "^(aarch64|arm64|ARM64)$")
set(LMM_PROCESSORS_arm32 "^arm(v[1-8].*)?$")  # 32-bit only: not arm64
# GCC 12 warns about _mm512_undefined_* inside its own AVX-512 headers (a known false positive).
set(LMM_AVX512 "-mavx512f -mavx512cd -mavx512dq -mavx512bw -mavx512vl -mfma \
$<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized> $<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>")
set(LMM_KERNEL_TUS
  "scalar      LMM_HAVE_SCALAR      any"
  "sse2        LMM_HAVE_SSE2        x86      -msse2"
  "sse41       LMM_HAVE_SSE41       x86      -msse4.1"
  "avx2        LMM_HAVE_AVX2        x86      -mavx2 -mfma"
  "avxvnni     LMM_HAVE_AVXVNNI     x86      -mavx2 -mfma -mavxvnni"
  "avx512      LMM_HAVE_AVX512      x86      ${LMM_AVX512}"
  "avx512vnni  LMM_HAVE_AVX512VNNI  x86      ${LMM_AVX512} -mavx512vnni"
  "neon64      LMM_HAVE_NEON        aarch64"
  "neondot     LMM_HAVE_NEONDOT     aarch64  -march=armv8.2-a+dotprod"
  "neon        LMM_HAVE_NEON        arm32")  # armv7: only when the target has NEON (below)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "${LMM_PROCESSORS_arm32}")
  include(CheckCXXSourceCompiles)
  check_cxx_source_compiles("#ifndef __ARM_NEON\n#error no neon\n#endif\nint main(){}" LMM_TARGET_HAS_NEON)
  if(NOT LMM_TARGET_HAS_NEON)
    set(LMM_PROCESSORS_arm32 "^$")  # armv7 without NEON: the scalar path only
  endif()
endif()

set(LMM_COMPILED_KERNELS)
foreach(row IN LISTS LMM_KERNEL_TUS)
  separate_arguments(row UNIX_COMMAND "${row}")
  list(POP_FRONT row tu define processors)
  if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "${LMM_PROCESSORS_${processors}}")
    continue()
  endif()
  if(NOT processors STREQUAL "any" AND NOT LMM_SIMD STREQUAL "AUTO")
    continue()
  endif()
  target_sources(lmm PRIVATE kernels/kernels_${tu}.cpp)
  set_source_files_properties(kernels/kernels_${tu}.cpp PROPERTIES COMPILE_OPTIONS "${row}")
  target_compile_definitions(lmm PRIVATE ${define})
  list(APPEND LMM_COMPILED_KERNELS ${tu})
endforeach()
message(STATUS "lmm kernels: ${LMM_COMPILED_KERNELS}")

# Installation: headers, the static library and a CMake package (find_package(lmm) ->
# lmm::lmm). xsimd and FlatBuffers are build-time only: nothing of them is needed to link.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS lmm EXPORT lmmTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/lmm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT lmmTargets NAMESPACE lmm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lmm)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/lmmConfig.cmake "include(\${CMAKE_CURRENT_LIST_DIR}/lmmTargets.cmake)\n")
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lmmConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lmmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/lmmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lmm)
# The licence travels with the package (share/doc/lmm/LICENSE).
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/lmm)
