/* Arm semihosting calls: operation in r0, argument in r1, then BKPT 0xAB (Armv7-M). */
#include "semihost.h"

static uint32_t semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

enum { kSysWrite0 = 0x04, kSysExit = 0x18 };
enum { kApplicationExit = 0x20026, kRunTimeErrorUnknown = 0x20023 };

void lmm_write(const char* text) { semihost(kSysWrite0, text); }

void lmm_write_u32(uint32_t value) {
  char digits[11];
  int i = 10;
  digits[i] = '\0';
  do {
    digits[--i] = (char)('0' + value % 10);
    value /= 10;
  } while (value != 0);
  lmm_write(digits + i);
}

void lmm_exit(int status) {
  /* On 32-bit Arm, SYS_EXIT takes the reason itself: ApplicationExit is a clean exit. */
  semihost(kSysExit, (const void*)(uintptr_t)(status == 0 ? kApplicationExit : kRunTimeErrorUnknown));
  for (;;) {
  }
}
