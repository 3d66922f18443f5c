# An engine's build using an installed lmm: find_package(lmm), link lmm::lmm, nothing else.
cmake_minimum_required(VERSION 3.25)
project(lmm_consumer CXX)
find_package(lmm REQUIRED CONFIG)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE lmm::lmm)
