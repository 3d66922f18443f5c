# WebAssembly with Debian's emscripten (3.1.6): the library and the JS module of wasm/ for
# browsers and node. ./run cross wasm drives it (two builds: SIMD128 kernels, and scalar only
# with -DLMM_SIMD=NONE for engines without SIMD128).
#
# Emscripten's own toolchain file calls the processor "x86" unless told otherwise, which would
# build lib/'s x86 kernel files (-mavx2 ...): here it is wasm32, which LMM_KERNEL_TUS knows.
set(EMSCRIPTEN_SYSTEM_PROCESSOR wasm32)
# Tests and programs run under node. Emscripten 3.1.6 fetches its .wasm with fetch() when there is
# one, and node 18+ has a fetch that takes no file paths: without it the loader reads the file.
find_program(LMM_NODE node NO_CMAKE_FIND_ROOT_PATH)
if(LMM_NODE)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${LMM_NODE};--no-experimental-fetch)
endif()
include(/usr/share/emscripten/cmake/Modules/Platform/Emscripten.cmake)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)  # flatc runs on the host

# Emscripten's JS optimizer (run at link time) needs acorn, which Debian installs for its own
# node in /usr/share/nodejs: a node from elsewhere (NodeSource's) does not look there.
if(EXISTS /usr/share/nodejs/acorn)
  set(CMAKE_C_LINKER_LAUNCHER env NODE_PATH=/usr/share/nodejs)
  set(CMAKE_CXX_LINKER_LAUNCHER env NODE_PATH=/usr/share/nodejs)
endif()

# What lmm builds for wasm: the library, wasm/ (the JS module, its node tests) and the trainer's
# FlatBuffers module (the tests' models are written with it). GoogleTest and Google Benchmark have
# no wasm build here, so neither do the tests, tools and benchmarks that use them. Emscripten
# turns off catching exceptions by default: the library is built without them.
set(LMM_BUILD_TESTS OFF CACHE BOOL "")
set(LMM_BUILD_BENCH OFF CACHE BOOL "")
set(LMM_BUILD_TOOLS OFF CACHE BOOL "")
set(LMM_NO_EXCEPTIONS ON CACHE BOOL "")
