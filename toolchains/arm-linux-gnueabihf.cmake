# Cross build for 32-bit ARM (armv7-a, hard float, NEON) with Debian's g++-arm-linux-gnueabihf;
# tests run under qemu-arm. Drop -mfpu=neon for a target without NEON: lmm then builds its
# scalar kernels only.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR armv7-a)
set(LMM_TRIPLE arm-linux-gnueabihf)
set(CMAKE_C_FLAGS_INIT "-march=armv7-a -mfpu=neon -mfloat-abi=hard")
set(CMAKE_CXX_FLAGS_INIT "-march=armv7-a -mfpu=neon -mfloat-abi=hard")
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross-common.cmake)
