# Shared by the bare-metal Cortex-M toolchain files, which set LMM_CORTEX_FLAGS (CPU and FPU) and
# LMM_MICRO_BOARD (the qemu-system-arm machine that runs the test firmware) first. Debian's
# gcc-arm-none-eabi with newlib (libnewlib-arm-none-eabi): no operating system, so only the
# heap-free micro runtime is built (LMM_NO_HEAP), without exceptions or RTTI.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# No OS to link a test program against: the compiler checks build a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)  # flatc and qemu run on the host
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(LMM_BARE_FLAGS "${LMM_CORTEX_FLAGS} -mthumb -ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${LMM_BARE_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${LMM_BARE_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${LMM_BARE_FLAGS} -fno-exceptions -fno-rtti -fno-threadsafe-statics")
# newlib-nano; nosys: no system calls (the firmware writes through semihosting itself).
set(CMAKE_EXE_LINKER_FLAGS_INIT "--specs=nano.specs --specs=nosys.specs -nostartfiles -Wl,--gc-sections")

set(LMM_NO_HEAP ON CACHE BOOL "Only the heap-free micro runtime" FORCE)
set(LMM_MICRO_BOARD ${LMM_MICRO_BOARD} CACHE STRING "qemu-system-arm machine of the test firmware")
