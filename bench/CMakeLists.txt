# The matching search's benchmark (a plain program: no Google Benchmark needed), with nanoflann's
# KD-tree as its peer when the build machine has it (libnanoflann-dev; header-only).
add_executable(lmm_bench_search search_bench.cpp search_nanoflann.cpp)
target_link_libraries(lmm_bench_search PRIVATE lmm::internal)
lmm_warnings(lmm_bench_search)
find_package(nanoflann CONFIG QUIET)
set(LMM_SEARCH_PEER_FLAGS -O3)
if(NOT CMAKE_CROSSCOMPILING)
  list(APPEND LMM_SEARCH_PEER_FLAGS -march=native)
endif()
if(TARGET nanoflann::nanoflann)
  target_link_libraries(lmm_bench_search PRIVATE nanoflann::nanoflann)
  set_source_files_properties(search_nanoflann.cpp PROPERTIES COMPILE_DEFINITIONS LMM_HAVE_NANOFLANN)
  # nanoflann's header trips some of our warnings; it is not our code.
  list(APPEND LMM_SEARCH_PEER_FLAGS -Wno-shadow -Wno-old-style-cast -Wno-cast-align)
else()
  message(STATUS "nanoflann not found: lmm_bench_search runs without its KD-tree peer (install libnanoflann-dev)")
endif()
set_source_files_properties(search_nanoflann.cpp PROPERTIES COMPILE_OPTIONS "${LMM_SEARCH_PEER_FLAGS}")

find_package(benchmark CONFIG QUIET)
if(NOT TARGET benchmark::benchmark)
  message(STATUS "Google Benchmark not found: the benchmarks are not built (install libbenchmark-dev)")
  return()
endif()
find_package(Eigen3 CONFIG QUIET)

add_executable(lmm_bench bench_main.cpp experiments.cpp peers.cpp limits_x86.cpp)
# The suite reads a model's insides through the library's internal lib/format/inspect.h only.
target_include_directories(lmm_bench PRIVATE ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(lmm_bench PRIVATE lmm::internal benchmark::benchmark)
lmm_warnings(lmm_bench)
# The peers get their best chance: -O3 and every instruction set of the build machine.
# GCC 12 warns about _mm512_undefined_* in its own AVX-512 headers (a known false positive).
set(LMM_GCC_AVX512_QUIRK $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized> $<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized>)
set_source_files_properties(limits_x86.cpp PROPERTIES COMPILE_OPTIONS "${LMM_GCC_AVX512_QUIRK}")
set(LMM_PEER_FLAGS -O3)
if(NOT CMAKE_CROSSCOMPILING)
  list(APPEND LMM_PEER_FLAGS -march=native)
endif()
set_source_files_properties(peers.cpp PROPERTIES COMPILE_OPTIONS "${LMM_PEER_FLAGS}")
if(TARGET Eigen3::Eigen)
  target_link_libraries(lmm_bench PRIVATE Eigen3::Eigen)
  set_source_files_properties(peers.cpp PROPERTIES COMPILE_DEFINITIONS LMM_HAVE_EIGEN)
  # Eigen's headers trip some of our warnings; they are not our code.
  set_source_files_properties(peers.cpp PROPERTIES COMPILE_OPTIONS
    "${LMM_PEER_FLAGS};-Wno-shadow;-Wno-old-style-cast;-Wno-cast-align;${LMM_GCC_AVX512_QUIRK}")
endif()
# The build's flags, recorded in every result file.
string(TOUPPER "${CMAKE_BUILD_TYPE}" LMM_BENCH_BUILD_TYPE)  # CMake's variable is CMAKE_CXX_FLAGS_RELEASE
string(JOIN " " LMM_BENCH_LIB_FLAGS ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${LMM_BENCH_BUILD_TYPE}})
string(JOIN " " LMM_BENCH_PEER_FLAGS ${LMM_PEER_FLAGS})
configure_file(bench_config.h.in ${CMAKE_CURRENT_BINARY_DIR}/bench_config.h @ONLY)
target_include_directories(lmm_bench PRIVATE ${CMAKE_CURRENT_BINARY_DIR})

add_executable(lmm_memory memory.cpp)
target_link_libraries(lmm_memory PRIVATE lmm::internal lmm_measure)
lmm_warnings(lmm_memory)

add_executable(lmm_characters characters.cpp)
target_link_libraries(lmm_characters PRIVATE lmm::internal lmm_measure)
lmm_warnings(lmm_characters)

# Many models in one run: the study's rows (train/lmm_train/study.py).
add_executable(lmm_bench_models models_bench.cpp)
target_include_directories(lmm_bench_models PRIVATE ${PROJECT_SOURCE_DIR}/lib ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lmm_bench_models PRIVATE lmm::internal benchmark::benchmark)
lmm_warnings(lmm_bench_models)
