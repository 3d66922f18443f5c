// Timing on qemu's MPS2 boards. qemu 7.2 does not model the DWT cycle counter (DEMCR and
// DWT_CYCCNT read as 0: "Read of unassigned area of PPB"), so there are no cycles to read.
// What it does model is SysTick, on a clock of virtual time; run with `-icount shift=0`
// (one nanosecond of virtual time per instruction) its ticks count instructions. The firmware
// calibrates ticks against a loop of known length and reports instructions: a count of the
// instructions the code executes, not of the cycles a real core would take (a Cortex-M7 issues
// up to two per cycle; loads and branches take more).
#pragma once

#include <cstdint>

#include "semihost.h"

extern "C" volatile std::uint32_t lmm_systick_wraps;  // startup.c's SysTick handler counts them

namespace lmm::micro_test {

using Ticks = std::uint64_t;

inline volatile std::uint32_t& reg(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
constexpr std::uintptr_t kSysTickCtrl = 0xE000E010u, kSysTickLoad = 0xE000E014u, kSysTickValue = 0xE000E018u;
constexpr std::uint32_t kSysTickMax = 0x00FFFFFFu;  // a 24-bit down-counter

inline Ticks now() {
  for (;;) {
    const std::uint32_t wraps = lmm_systick_wraps;
    const std::uint32_t value = reg(kSysTickValue) & kSysTickMax;
    if (wraps == lmm_systick_wraps) return Ticks(wraps) * (kSysTickMax + 1) + (kSysTickMax - value);
  }
}

// SysTick from the processor clock, interrupting at every wrap.
inline void start() {
  reg(kSysTickLoad) = kSysTickMax;
  reg(kSysTickValue) = 0;
  reg(kSysTickCtrl) = 0x7u;  // enable, interrupt, processor clock
}

// A loop of exactly 2 instructions per iteration (subs, bne).
inline void spin(std::uint32_t iterations) {
  __asm volatile(
      "1:\n\t"
      "subs %0, %0, #1\n\t"
      "bne 1b"
      : "+r"(iterations)
      :
      : "cc");
}

// Ticks per 2^20 instructions, measured once.
inline std::uint64_t ticks_per_mega_instruction() {
  static std::uint64_t cached = 0;
  if (cached == 0) {
    constexpr std::uint32_t kIterations = 1u << 20;  // 2^21 instructions
    const Ticks t0 = now();
    spin(kIterations);
    const Ticks t1 = now();
    cached = (t1 - t0) / 2;
    if (cached == 0) cached = 1;
  }
  return cached;
}

// Ticks converted to instructions.
inline std::uint64_t instructions(Ticks ticks) { return (ticks << 20) / ticks_per_mega_instruction(); }

inline const char* unit() { return "instructions"; }

inline void report() {
  lmm_write("timer: SysTick under qemu -icount (");
  lmm_write_u32(static_cast<std::uint32_t>(ticks_per_mega_instruction()));
  lmm_write(" ticks per 2^20 instructions); qemu does not model the DWT cycle counter\n");
}

}  // namespace lmm::micro_test
