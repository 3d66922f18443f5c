add_custom_command(
  OUTPUT ${LMM_GENERATED_DIR}/lmm_generated.h
  COMMAND ${LMM_FLATC} --cpp -o ${LMM_GENERATED_DIR} ${LMM_SCHEMA}
  DEPENDS ${LMM_SCHEMA}
  COMMENT "flatc: generating the C++ reader for schemas/lmm.fbs")
add_custom_target(lmm_schema_cpp DEPENDS ${LMM_GENERATED_DIR}/lmm_generated.h)

# The micro runtime (include/lmm/micro.h): the heap-free core, alone as lmm_micro for targets
# without a heap (LMM_NO_HEAP, the bare-metal builds of toolchains/arm-none-eabi-*.cmake), and
# also compiled into the full library below. It uses no exceptions and no RTTI in any build.
set(LMM_PRIVATE_NAMESPACES flatbuffers=lmm_private_flatbuffers xsimd=lmm_private_xsimd)
set(LMM_MICRO_SOURCES format/names.cpp micro/load.cpp micro/run.cpp pose/quat.cpp)
add_library(lmm_micro STATIC ${LMM_MICRO_SOURCES})
add_library(lmm::micro ALIAS lmm_micro)
add_dependencies(lmm_micro lmm_schema_cpp)
target_include_directories(lmm_micro PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lmm_micro SYSTEM PRIVATE ${LMM_GENERATED_DIR})
target_link_libraries(lmm_micro PRIVATE lmm_flatbuffers)
target_compile_features(lmm_micro PUBLIC cxx_std_17)
target_compile_definitions(lmm_micro PUBLIC LMM_STATIC PRIVATE LMM_BUILDING ${LMM_PRIVATE_NAMESPACES})
target_compile_options(lmm_micro PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off -fno-exceptions -fno-rtti>)
lmm_warnings(lmm_micro)
if(LMM_NO_HEAP)
  return()  # nothing that needs a heap
endif()

# The library is compiled once, as objects (position-independent, internals hidden: a shared
# lmm exports only what include/lmm marks LMM_API), and linked three ways:
#   lmm           the library engines use and `install` ships: static, or shared when
#                 BUILD_SHARED_LIBS is ON (SONAME liblmm.so.<major>.<minor> while 0.x);
#   lmm_internal  a static archive for lmm's own tools, tests and benchmarks, which reach into lib/;
#   lmm_shared    (tests only, when lmm is static) a shared build for the trainer's ctypes binding.
# lmm compiles its copies of FlatBuffers and xsimd (header-only) into namespaces of its own, so
# that no symbol of theirs in liblmm can collide with an engine's own copy of either library, of
# whatever version: a static archive cannot hide its symbols, but it can name them apart. (A
# macro does not touch #include names, only the code the headers declare.) Everything built
# against lmm's internals (lmm_internal: tools, tests, benchmarks) uses the same names.
add_library(lmm_objects OBJECT
  ${LMM_MICRO_SOURCES}
  c_api.cpp
  util/aligned.cpp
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
add_dependencies(lmm_objects lmm_schema_cpp)
# lmm/version.h is generated from VERSION; it is public and installed with the other headers.
set(LMM_PUBLIC_GENERATED ${LMM_GENERATED_DIR}/include)
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${LMM_PUBLIC_GENERATED}/lmm/version.h @ONLY)
target_include_directories(lmm_objects
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${LMM_PUBLIC_GENERATED}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lmm_objects SYSTEM PRIVATE ${LMM_GENERATED_DIR})
target_link_libraries(lmm_objects PRIVATE lmm_xsimd lmm_flatbuffers)
target_compile_features(lmm_objects PUBLIC cxx_std_17)
target_compile_definitions(lmm_objects PRIVATE LMM_BUILDING ${LMM_PRIVATE_NAMESPACES})
# The int8 arithmetic is defined with separate roundings of products and sums: never let the
# compiler fuse them behind our back (explicit FMAs stay FMAs).
target_compile_options(lmm_objects PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
# GCC makes static data members of templates "unique" global symbols, which ignore visibility
# (a shared lmm would export them): plain weak ones stay hidden.
target_compile_options(lmm_objects PRIVATE $<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)
if(LMM_NO_EXCEPTIONS)
  # For engines built without exceptions and RTTI: lmm uses neither (an allocation failure in a
  # standard container then ends the program, as it does in such an engine; lmm's own large
  # buffers come from lmm::set_allocator and fail as error codes).
  target_compile_options(lmm_objects PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-exceptions -fno-rtti>
                                             $<$<CXX_COMPILER_ID:MSVC>:/GR->)
  target_compile_definitions(lmm_objects PRIVATE LMM_NO_EXCEPTIONS)
endif()
set_target_properties(lmm_objects PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
                                             VISIBILITY_INLINES_HIDDEN ON)
lmm_warnings(lmm_objects)

# Whoever links one of the libraries gets the public headers (and, from a static one, knows it
# is static: LMM_STATIC, which lmm/export.h needs on Windows).
function(lmm_library_target target kind)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                              $<BUILD_INTERFACE:${LMM_PUBLIC_GENERATED}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_17)
  if(kind STREQUAL "STATIC")
    target_compile_definitions(${target} PUBLIC LMM_STATIC)
  endif()
  # version.cpp is compiled into each library itself, not taken from lmm_objects: it makes the
  # library a C++ one to CMake (a merged object alone has no language), so that programs in C
  # that link it, here or through the installed package, are linked with the C++ runtime.
  target_sources(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/version.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE LMM_BUILDING)
  set_target_properties(${target} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                             POSITION_INDEPENDENT_CODE ON)
  lmm_warnings(${target})
endfunction()
include(GNUInstallDirs)

if(BUILD_SHARED_LIBS)
  set(LMM_KIND SHARED)
  add_library(lmm SHARED $<TARGET_OBJECTS:lmm_objects>)
  # 0.x: a minor release may change the ABI, so the SONAME carries major.minor.
  if(PROJECT_VERSION_MAJOR EQUAL 0)
    set(LMM_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  else()
    set(LMM_SOVERSION ${PROJECT_VERSION_MAJOR})
  endif()
  set_target_properties(lmm PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${LMM_SOVERSION})
else()
  set(LMM_KIND STATIC)
  add_library(lmm STATIC $<TARGET_OBJECTS:lmm_objects>)
endif()
add_library(lmm::lmm ALIAS lmm)
lmm_library_target(lmm ${LMM_KIND})
set_target_properties(lmm PROPERTIES EXPORT_NAME lmm OUTPUT_NAME lmm)

add_library(lmm_internal STATIC $<TARGET_OBJECTS:lmm_objects>)
add_library(lmm::internal ALIAS lmm_internal)
lmm_library_target(lmm_internal STATIC)
target_include_directories(lmm_internal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lmm_internal SYSTEM PUBLIC ${LMM_GENERATED_DIR})
target_compile_definitions(lmm_internal INTERFACE ${LMM_PRIVATE_NAMESPACES})

if(LMM_BUILD_TESTS AND NOT BUILD_SHARED_LIBS)
  add_library(lmm_shared SHARED $<TARGET_OBJECTS:lmm_objects>)
  lmm_library_target(lmm_shared SHARED)
  set_target_properties(lmm_shared PROPERTIES OUTPUT_NAME lmm LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/shared
                                              RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/shared)
endif()

# One translation unit per instruction set, each with its own flags: one row per kernels_<tu>.cpp,
#   "tu  macro  processors  flags..."
# tu: the file suffix; macro: defined when it is built (the `have` column of kernels/paths.def);
# processors: which LMM_PROCESSORS_<name> regex CMAKE_SYSTEM_PROCESSOR must match; flags: its
# compile options. With LMM_SIMD=NONE only the rows for `any` processor are built.
set(LMM_PROCESSORS_any ".*")
set(LMM_PROCESSORS_x86 "^(x86_64|AMD64|amd64|i[3-6]86)$")
set(LMM_PROCESSORS_aarch64 "^(aarch64|arm64|ARM64)$")
set(LMM_PROCESSORS_arm32 "^arm(v[1-8].*)?$")  # 32-bit only: not arm64
set(LMM_PROCESSORS_wasm32 "^wasm32$")  # toolchains/wasm32-emscripten.cmake says so (emscripten's own: "x86")
# The x86 flags per compiler. GCC and Clang, clang-cl included (it takes the -m options as they
# are), name each extension. MSVC has only /arch: levels and compiles any intrinsic without one;
# its x64 baseline is SSE2, and xsimd assumes SSE4.2 there (xsimd_config.hpp), so the SSE2 and
# SSE4.1 files get no flag (the SSE2 path then needs SSE4.2 too: every x64 CPU since 2011 has
# it). The MSVC rows are written from its documentation and not built here (no MSVC on Linux).
if(CMAKE_CXX_COMPILER_ID STREQUAL "MSVC")
  set(LMM_SSE2 "")
  set(LMM_SSE41 "")
  set(LMM_AVX2 "/arch:AVX2")
  set(LMM_AVXVNNI "/arch:AVX2")
  set(LMM_AVX512 "/arch:AVX512")
  set(LMM_AVX512VNNI "/arch:AVX512")
else()
  set(LMM_SSE2 "-msse2")
  set(LMM_SSE41 "-msse4.1")
  set(LMM_AVX2 "-mavx2 -mfma")
  set(LMM_AVXVNNI "-mavx2 -mfma -mavxvnni")
  # GCC 12 warns about _mm512_undefined_* inside its own AVX-512 headers (a known false positive).
  set(LMM_AVX512 "-mavx512f -mavx512cd -mavx512dq -mavx512bw -mavx512vl -mfma \
$<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized> $<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>")
  set(LMM_AVX512VNNI "${LMM_AVX512} -mavx512vnni")
endif()
set(LMM_KERNEL_TUS
  "scalar      LMM_HAVE_SCALAR      any"
  "sse2        LMM_HAVE_SSE2        x86      ${LMM_SSE2}"
  "sse41       LMM_HAVE_SSE41       x86      ${LMM_SSE41}"
  "avx2        LMM_HAVE_AVX2        x86      ${LMM_AVX2}"
  "avxvnni     LMM_HAVE_AVXVNNI     x86      ${LMM_AVXVNNI}"
  "avx512      LMM_HAVE_AVX512      x86      ${LMM_AVX512}"
  "avx512vnni  LMM_HAVE_AVX512VNNI  x86      ${LMM_AVX512VNNI}"
  "neon64      LMM_HAVE_NEON        aarch64"
  "neondot     LMM_HAVE_NEONDOT     aarch64  -march=armv8.2-a+dotprod"
  "neon        LMM_HAVE_NEON        arm32"  # armv7: only when the target has NEON (below)
  "wasm        LMM_HAVE_WASM        wasm32   -msimd128 -msse4.1")  # SSE4.1 intrinsics onto SIMD128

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
  target_sources(lmm_objects PRIVATE kernels/kernels_${tu}.cpp)
  set_source_files_properties(kernels/kernels_${tu}.cpp PROPERTIES COMPILE_OPTIONS "${row}")
  target_compile_definitions(lmm_objects PRIVATE ${define})
  list(APPEND LMM_COMPILED_KERNELS ${tu})
endforeach()
message(STATUS "lmm kernels: ${LMM_COMPILED_KERNELS}")

# Installation: headers, the library and a CMake package (find_package(lmm) -> lmm::lmm).
# xsimd and FlatBuffers are build-time only: nothing of them is needed to link.
include(CMakePackageConfigHelpers)
install(TARGETS lmm EXPORT lmmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/lmm ${LMM_PUBLIC_GENERATED}/lmm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT lmmTargets NAMESPACE lmm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lmm)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/lmmConfig.cmake "include(\${CMAKE_CURRENT_LIST_DIR}/lmmTargets.cmake)\n")
# 0.x: any minor release may break the API, so a request for 0.1 accepts 0.1.z only
# (SameMinorVersion); from 1.0 on, SameMajorVersion.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(LMM_COMPATIBILITY SameMinorVersion)
else()
  set(LMM_COMPATIBILITY SameMajorVersion)
endif()
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lmmConfigVersion.cmake COMPATIBILITY ${LMM_COMPATIBILITY})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lmmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/lmmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lmm)
# The licence travels with the package (share/doc/lmm/LICENSE).
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/lmm)
