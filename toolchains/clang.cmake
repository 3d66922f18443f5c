# Native build with clang: proves the code builds warning-free with a second compiler.
set(CMAKE_C_COMPILER clang)
set(CMAKE_CXX_COMPILER clang++)
