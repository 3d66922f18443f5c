# An engine's build using an installed lmm: find_package(lmm), link lmm::lmm, nothing else.
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<where lmm is installed>
#   cmake --build build-consumer
#   build-consumer/pose_cpp MODEL.lmm    build-consumer/pose_c MODEL.lmm
cmake_minimum_required(VERSION 3.22)
project(lmm_consumer C CXX)

# 0.x: a request for 0.1 takes any 0.1.z and nothing else (lmmConfigVersion.cmake).
set(LMM_WANTED_VERSION 0.1 CACHE STRING "The lmm version this program is written for")
find_package(lmm ${LMM_WANTED_VERSION} REQUIRED CONFIG)

# C++: lmm/lmm.h.
add_executable(pose_cpp main.cpp)
target_link_libraries(pose_cpp PRIVATE lmm::lmm)
target_compile_features(pose_cpp PRIVATE cxx_std_17)

# C: lmm/lmm_c.h (a C11 program; CMake links the C++ runtime that lmm needs).
add_executable(pose_c main.c)
target_link_libraries(pose_c PRIVATE lmm::lmm)
set_target_properties(pose_c PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(pose_cpp PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_compile_options(pose_c PRIVATE -Wall -Wextra -Wpedantic -Werror)
endif()
