# Bare-metal Cortex-M7 (Armv7E-M: DSP instructions; double-precision FPU), tested on qemu's MPS2
# AN500 board: ./run cross cortex-m7.
set(LMM_CORTEX_FLAGS "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard")
set(LMM_MICRO_BOARD mps2-an500)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
