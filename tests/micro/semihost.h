/* Output and exit through Arm semihosting (qemu -semihosting-config enable=on): no heap, no
   stdio, no system calls of newlib's. */
#pragma once

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Writes a NUL-terminated string to the host's standard output. */
void lmm_write(const char* text);
/* Writes an unsigned decimal number. */
void lmm_write_u32(uint32_t value);
/* Ends qemu: status 0 as a normal exit, anything else as a failure (qemu then exits 1). */
__attribute__((noreturn)) void lmm_exit(int status);
/* Bytes of stack used so far (startup.c paints it). */
uint32_t lmm_stack_used(void);

#ifdef __cplusplus
}
#endif
