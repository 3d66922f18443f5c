// Instruction-set paths of the dense kernels. Auto picks the best one this CPU runs, unless the
// LMM_ARCH environment variable names another (for tools, tests and benchmarks).
#pragma once

#include <string_view>
#include <vector>

namespace lmm {

enum class KernelPath : int {
  Auto = 0,
  Scalar,  // plain C++, every target
  SSE2,    // x86-64 baseline
  SSE41,
  AVX2,        // AVX2 + FMA
  AVXVNNI,     // AVX2 + FMA + AVX-VNNI (int8 vpdpbusd on 256-bit registers)
  AVX512,      // AVX-512 F/CD/DQ/BW/VL
  AVX512VNNI,  // AVX-512 + VNNI (int8 vpdpbusd on 512-bit registers)
  NEON,        // armv7 NEON or aarch64 Advanced SIMD
  NEONDOT,     // aarch64 with the dot-product extension (int8 sdot)
};

// "scalar", "sse2", "sse4.1", "avx2", "avxvnni", "avx512", "avx512vnni", "neon", "neondot", "auto".
const char* kernel_path_name(KernelPath path) noexcept;
// Accepts the names above (case-insensitive); false when the name is unknown.
bool parse_kernel_path(std::string_view name, KernelPath* out) noexcept;

// Compiled into this build and runnable on this CPU, best last. Always contains Scalar.
std::vector<KernelPath> available_kernel_paths();
bool kernel_path_available(KernelPath path) noexcept;
// The best available path, or LMM_ARCH when it is set to an available path.
KernelPath default_kernel_path() noexcept;

}  // namespace lmm
