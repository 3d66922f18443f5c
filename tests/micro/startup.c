/* Reset and fault handling for the test firmware on qemu's MPS2 boards: the vector table, .data
   and .bss set up, the FPU enabled, the stack painted (to measure its high-water mark), static
   constructors run, then main; its result ends qemu through semihosting. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[];
extern uint32_t __stack_bottom[], __stack_top[];
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);
int main(void);

#define LMM_STACK_PAINT 0xA5A5A5A5u

/* Bytes of stack ever used: the painted words no longer holding the paint. */
uint32_t lmm_stack_used(void) {
  const uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == LMM_STACK_PAINT) ++p;
  return (uint32_t)((uintptr_t)__stack_top - (uintptr_t)p);
}

/* SysTick wraps (timer.h counts time with them). */
volatile uint32_t lmm_systick_wraps = 0;
static void systick(void) { ++lmm_systick_wraps; }

static void fault(void) {
  lmm_write("lmm micro: FAIL (processor fault)\n");
  lmm_exit(1);
}

void lmm_reset(void) {
  for (uint32_t *s = __data_load, *d = __data_start; d < __data_end;) *d++ = *s++;
  for (uint32_t* d = __bss_start; d < __bss_end;) *d++ = 0;
  /* CPACR: full access to coprocessors 10 and 11 (the FPU), before any float instruction. */
  *(volatile uint32_t*)0xE000ED88u |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
  /* Paint the stack below the current frame (this function's frame sits near its top). */
  uint32_t* sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  for (uint32_t* p = __stack_bottom; p < sp - 16; ++p) *p = LMM_STACK_PAINT;
  for (void (**f)(void) = __init_array_start; f < __init_array_end; ++f) (*f)();
  lmm_exit(main());
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)__stack_top,
    lmm_reset,
    fault,
    fault,
    fault,
    fault,
    fault,
    0,
    0,
    0,
    0,
    fault,
    fault,
    0,
    fault,
    systick};
