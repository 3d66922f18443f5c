add_custom_command(
  OUTPUT ${LMM_GENERATED_DIR}/lmm_generated.h
  COMMAND ${LMM_FLATC} --cpp -o ${LMM_GENERATED_DIR} ${LMM_SCHEMA}
  DEPENDS ${LMM_SCHEMA}
  COMMENT "flatc: generating the C++ reader for schemas/lmm.fbs")
add_custom_target(lmm_schema_cpp DEPENDS ${LMM_GENERATED_DIR}/lmm_generated.h)

add_library(lmm STATIC
  format/load.cpp
  format/validate.cpp
  format/pack.cpp
  format/reference.cpp
  kernels/dispatch.cpp
  kernels/kernels_scalar.cpp
  decompress.cpp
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

# One translation unit per instruction set, each with its own flags.
function(lmm_kernel_tu name define)
  target_sources(lmm PRIVATE kernels/kernels_${name}.cpp)
  set_source_files_properties(kernels/kernels_${name}.cpp PROPERTIES COMPILE_OPTIONS "${ARGN}")
  target_compile_definitions(lmm PRIVATE ${define})
  list(APPEND LMM_COMPILED_KERNELS ${name})
  set(LMM_COMPILED_KERNELS ${LMM_COMPILED_KERNELS} PARENT_SCOPE)
endfunction()

set(LMM_COMPILED_KERNELS scalar)
if(LMM_SIMD STREQUAL "AUTO")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i[3-6]86)$")
    lmm_kernel_tu(sse2 LMM_HAVE_SSE2 -msse2)
    lmm_kernel_tu(sse41 LMM_HAVE_SSE41 -msse4.1)
    lmm_kernel_tu(avx2 LMM_HAVE_AVX2 -mavx2 -mfma)
    # GCC 12 warns about _mm512_undefined_* inside its own AVX-512 headers (a known false positive).
    set(LMM_AVX512_FLAGS -mavx512f -mavx512cd -mavx512dq -mavx512bw -mavx512vl -mfma
        $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized> $<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>)
    lmm_kernel_tu(avx512 LMM_HAVE_AVX512 ${LMM_AVX512_FLAGS})
    lmm_kernel_tu(avx512vnni LMM_HAVE_AVX512VNNI ${LMM_AVX512_FLAGS} -mavx512vnni)
    lmm_kernel_tu(avxvnni LMM_HAVE_AVXVNNI -mavx2 -mfma -mavxvnni)
  elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
    lmm_kernel_tu(neon64 LMM_HAVE_NEON64)
    lmm_kernel_tu(neondot LMM_HAVE_NEONDOT -march=armv8.2-a+dotprod)
  elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
    include(CheckCXXSourceCompiles)
    check_cxx_source_compiles("#ifndef __ARM_NEON\n#error no neon\n#endif\nint main(){}" LMM_TARGET_HAS_NEON)
    if(LMM_TARGET_HAS_NEON)
      lmm_kernel_tu(neon LMM_HAVE_NEON)
    endif()
  endif()
endif()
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
