# Bare-metal Cortex-M4F (Armv7E-M: DSP instructions; single-precision FPU), tested on qemu's MPS2
# AN386 board: ./run cross cortex-m4.
set(LMM_CORTEX_FLAGS "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(LMM_MICRO_BOARD mps2-an386)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
