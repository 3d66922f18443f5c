// Instruction-set paths of the dense kernels. Auto picks the best one this CPU runs, unless the
// LMM_ARCH environment variable names another (for tools, tests and benchmarks).
#pragma once

#include <string_view>
#include <vector>
#include "lmm/export.h"

namespace lmm {

// The values are ABI: never renumber. Every path has its row, with the same value, in the
// library's table of paths (lib/kernels/paths.def), which says its name, how it is built and when
// it runs; the build fails when the two disagree.
enum class KernelPath : int {
  Auto = 0,
  Scalar = 1,      // plain C++, every target
  SSE2 = 2,        // x86-64 baseline
  SSE41 = 3,       // SSE4.1
  AVX2 = 4,        // AVX2 + FMA
  AVXVNNI = 5,     // AVX2 + FMA + AVX-VNNI (int8 vpdpbusd on 256-bit registers)
  AVX512 = 6,      // AVX-512 F/CD/DQ/BW/VL
  AVX512VNNI = 7,  // AVX-512 + VNNI (int8 vpdpbusd on 512-bit registers)
  NEON = 8,        // armv7 NEON or aarch64 Advanced SIMD
  NEONDOT = 9,     // aarch64 with the dot-product extension (int8 sdot)
  WASM = 10,       // WebAssembly SIMD128 (emscripten)
};

// The path's lower-case name: "scalar", "sse2", "sse4.1", "avx2", ..., or "auto"; "unknown" for a
// value that is no path.
LMM_API const char* kernel_path_name(KernelPath path) noexcept;
// Accepts the names kernel_path_name gives, case-insensitive and with or without their dots
// ("sse41"); false when the name is unknown.
LMM_API bool parse_kernel_path(std::string_view name, KernelPath* out) noexcept;

// Compiled into this build and runnable on this CPU, best last. Always contains Scalar.
LMM_API std::vector<KernelPath> available_kernel_paths();
// Whether `path` is compiled into this build and runs on this CPU (false for Auto).
LMM_API bool kernel_path_available(KernelPath path) noexcept;
// The best available path, or LMM_ARCH when it is set to an available path.
LMM_API KernelPath default_kernel_path() noexcept;

}  // namespace lmm
