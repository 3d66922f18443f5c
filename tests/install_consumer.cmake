# ctest driver: install lmm into WORK/prefix, then configure, build and run examples/consumer (its
# C++ and its C program) against the installed package, on each model of MODELS.
#   BUILD given: install that build (the calling one, whose library is of kind KIND); otherwise
#   configure and build lmm of kind KIND from LMM_SOURCE first and install that.
#   KIND=static: check with nm that the archive defines no FlatBuffers or xsimd symbol (they would
#                collide with an engine's own copies).
#   KIND=shared: check that the programs load liblmm.so.<SONAME> and that it exports nothing but
#                lmm's API.
# Both: the package's version rule (0.x: a request for 0.1 takes 0.1.z only), the licence.
cmake_minimum_required(VERSION 3.22)
file(REMOVE_RECURSE ${WORK})

function(run_checked what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE r OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(r)
    message(FATAL_ERROR "${what} failed (${r}):\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(flags "")
if(SANITIZE)  # a sanitized lmm needs a sanitized program around it
  set(flags -DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE} -DCMAKE_C_FLAGS=-fsanitize=${SANITIZE}
            -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE})
endif()

if(NOT BUILD)
  if(KIND STREQUAL "shared")
    set(shared ON)
  else()
    set(shared OFF)
  endif()
  run_checked("configuring a ${KIND} lmm"
              ${CMAKE_COMMAND} -S ${LMM_SOURCE} -B ${WORK}/lmm -DBUILD_SHARED_LIBS=${shared} -DCMAKE_BUILD_TYPE=Release
              -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DLMM_BUILD_TESTS=OFF -DLMM_BUILD_BENCH=OFF
              -DLMM_BUILD_TOOLS=OFF -DLMM_BUILD_TRAINER=OFF)
  run_checked("building a ${KIND} lmm" ${CMAKE_COMMAND} --build ${WORK}/lmm --parallel 2)
  set(BUILD ${WORK}/lmm)
endif()
run_checked("installing lmm" ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
set(prefix ${WORK}/prefix)
foreach(f share/doc/lmm/LICENSE include/lmm/lmm.h include/lmm/lmm_c.h include/lmm/version.h include/lmm/export.h)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the install has no ${f}")
  endif()
endforeach()
file(GLOB_RECURSE libs ${prefix}/lib*/liblmm*)
if(KIND STREQUAL "static")
  list(FILTER libs INCLUDE REGEX "\\.a$")
else()
  list(FILTER libs INCLUDE REGEX "\\.so\\.${VERSION}$")  # the file; the SONAME link points to it
endif()
list(LENGTH libs n)
if(NOT n EQUAL 1)
  message(FATAL_ERROR "expected one ${KIND} liblmm in the install, found: ${libs}")
endif()

# Symbols: defined and visible from outside, demangled.
if(KIND STREQUAL "static")
  run_checked("nm" ${NM} -C --defined-only --extern-only ${libs})
else()
  run_checked("nm" ${NM} -C -D --defined-only ${libs})
endif()
string(REGEX MATCHALL "[^\n]*[ :](flatbuffers|xsimd)::[^\n]*" leaked "${run_output}")
if(leaked)
  list(GET leaked 0 first)
  message(FATAL_ERROR "liblmm (${KIND}) defines FlatBuffers or xsimd symbols that an engine's copies would collide with, e.g.\n${first}")
endif()
if(KIND STREQUAL "shared")
  # A shared lmm exports its API: lmm:: names (not lmm::detail) and the C API's lmm_ functions
  # (what else nm lists comes from the C++ runtime: std::, and the symbols without a name space).
  string(REGEX MATCHALL "[^\n]* lmm::detail::[^\n]*" internal "${run_output}")
  if(internal)
    list(GET internal 0 first)
    message(FATAL_ERROR "the shared liblmm exports internals, e.g.\n${first}")
  endif()
  foreach(api "lmm_decompress" "lmm::Model::load_file" "lmm::decompress(")
    string(FIND "${run_output}" "${api}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "the shared liblmm does not export ${api}")
    endif()
  endforeach()
endif()

# The version rule: this version satisfies a request for its major.minor; the next minor does not.
string(REGEX MATCH "^([0-9]+)\\.([0-9]+)" mm "${VERSION}")
math(EXPR next_minor "${CMAKE_MATCH_2} + 1")
execute_process(COMMAND ${CMAKE_COMMAND} -S ${EXAMPLE} -B ${WORK}/too_new -DCMAKE_PREFIX_PATH=${prefix}
                        -DLMM_WANTED_VERSION=${CMAKE_MATCH_1}.${next_minor} RESULT_VARIABLE r OUTPUT_QUIET ERROR_QUIET)
if(r EQUAL 0)
  message(FATAL_ERROR "find_package(lmm ${CMAKE_MATCH_1}.${next_minor}) accepted lmm ${VERSION}")
endif()

run_checked("configuring the consumer"
            ${CMAKE_COMMAND} -S ${EXAMPLE} -B ${WORK}/build -DCMAKE_PREFIX_PATH=${prefix} -DLMM_WANTED_VERSION=${mm}
            -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_C_COMPILER=${C_COMPILER} ${flags})
run_checked("building the consumer" ${CMAKE_COMMAND} --build ${WORK}/build)
if(KIND STREQUAL "shared")
  run_checked("readelf" readelf -d ${WORK}/build/pose_c)
  if(NOT run_output MATCHES "NEEDED[^\n]*liblmm\\.so\\.${mm}")
    message(FATAL_ERROR "pose_c does not load liblmm.so.${mm}:\n${run_output}")
  endif()
endif()
foreach(model ${MODELS})
  foreach(program pose_cpp pose_c)
    run_checked("${program} ${model}" ${WORK}/build/${program} ${model})
    if(NOT run_output MATCHES "lmm ${VERSION}")
      message(FATAL_ERROR "${program} printed:\n${run_output}")
    endif()
  endforeach()
endforeach()
message(STATUS "examples/consumer against the ${KIND} package: both programs ran on every model")
