// Run-time choice of the kernel path: what this build compiled (LMM_HAVE_<ISA>) intersected with
// what this CPU and its operating system support. Everything per path comes from the table of
// paths, kernels/paths.def.
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <string>

#include "kernels/kernels.h"
#include "lmm/kernel_path.h"

// x86 under any compiler: GCC and Clang (MinGW's too) have <cpuid.h>; MSVC has the same
// instructions as intrinsics in <intrin.h>.
#if defined(__x86_64__) || defined(__i386__) || defined(_M_X64) || defined(_M_IX86)
#define LMM_X86 1
#if defined(_MSC_VER) && !defined(__clang__)
#include <intrin.h>
#else
#include <cpuid.h>
#endif
#endif
#if defined(__aarch64__) && defined(__linux__)
#include <sys/auxv.h>
#endif

namespace lmm {
namespace {

struct CpuFeatures {
  bool sse2 = false, sse41 = false, avx2_fma = false, avxvnni = false;
  bool avx512 = false, avx512vnni = false, neon = false, neondot = false;
};

#if defined(LMM_X86)
// CPUID leaf `leaf`, sub-leaf `sub` into a, b, c, d (EAX..EDX); false when the CPU's highest
// basic leaf is below `leaf` (the registers are then left at 0).
bool cpuid(unsigned leaf, unsigned sub, unsigned& a, unsigned& b, unsigned& c, unsigned& d) noexcept {
  a = b = c = d = 0;
#if defined(_MSC_VER) && !defined(__clang__)
  int r[4] = {0, 0, 0, 0};
  __cpuid(r, 0);
  if (static_cast<unsigned>(r[0]) < leaf) return false;
  __cpuidex(r, static_cast<int>(leaf), static_cast<int>(sub));
  a = static_cast<unsigned>(r[0]);
  b = static_cast<unsigned>(r[1]);
  c = static_cast<unsigned>(r[2]);
  d = static_cast<unsigned>(r[3]);
  return true;
#else
  return __get_cpuid_count(leaf, sub, &a, &b, &c, &d) != 0;
#endif
}

// XCR0, the register state the operating system saves on context switches (Linux and Windows
// alike set it through XSETBV); call it only when CPUID says OSXSAVE.
unsigned long long xcr0() noexcept {
#if defined(_MSC_VER) && !defined(__clang__)
  return _xgetbv(0);
#else
  // The instruction itself: GCC's _xgetbv intrinsic needs -mxsave, which this file is not built with.
  unsigned lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return (static_cast<unsigned long long>(hi) << 32) | lo;
#endif
}
#endif

CpuFeatures detect_cpu() noexcept {
  CpuFeatures f;
#if defined(LMM_X86)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!cpuid(1, 0, a, b, c, d)) return f;
  f.sse2 = (d >> 26) & 1;
  f.sse41 = (c >> 19) & 1;
  const bool fma = (c >> 12) & 1;
  const bool osxsave = (c >> 27) & 1;
  const bool avx = (c >> 28) & 1;
  // The OS must save the wider registers on context switches (XCR0), not only the CPU have them.
  // Bits 1-2: XMM and YMM state; 5-7: the AVX-512 opmask and ZMM state.
  const unsigned long long os_state = osxsave ? xcr0() : 0;
  const bool os_ymm = (os_state & 0x6) == 0x6;
  const bool os_zmm = (os_state & 0xE6) == 0xE6;
  if (cpuid(7, 0, a, b, c, d)) {
    const bool avx2 = (b >> 5) & 1;
    const bool avx512f = (b >> 16) & 1, avx512dq = (b >> 17) & 1, avx512cd = (b >> 28) & 1;
    const bool avx512bw = (b >> 30) & 1, avx512vl = (b >> 31) & 1;
    const bool avx512vnni = (c >> 11) & 1;
    cpuid(7, 1, a, b, c, d);
    const bool avxvnni = (a >> 4) & 1;
    f.avx2_fma = avx && avx2 && fma && os_ymm;
    f.avxvnni = f.avx2_fma && avxvnni;
    f.avx512 = f.avx2_fma && os_zmm && avx512f && avx512dq && avx512cd && avx512bw && avx512vl;
    f.avx512vnni = f.avx512 && avx512vnni;
  }
#elif defined(__aarch64__)
  f.neon = true;
#if defined(__linux__) && defined(HWCAP_ASIMDDP)
  f.neondot = (getauxval(AT_HWCAP) & HWCAP_ASIMDDP) != 0;
#endif
#elif defined(__ARM_NEON)
  f.neon = true;  // built with -mfpu=neon: the target has it by definition
#endif
  return f;
}

const CpuFeatures& cpu() noexcept {
  static const CpuFeatures features = detect_cpu();
  return features;
}

// Whether this CPU and OS run each path (the `runs` column of kernels/paths.def).
bool runs_scalar() noexcept { return true; }
bool runs_sse2() noexcept { return cpu().sse2; }
bool runs_sse41() noexcept { return cpu().sse41; }
bool runs_avx2() noexcept { return cpu().avx2_fma; }
bool runs_avxvnni() noexcept { return cpu().avxvnni; }
bool runs_avx512() noexcept { return cpu().avx512; }
bool runs_avx512vnni() noexcept { return cpu().avx512vnni; }
bool runs_neon() noexcept { return cpu().neon; }
bool runs_neondot() noexcept { return cpu().neondot; }
// An engine without SIMD128 refuses a module with any SIMD128 instruction in it, whole: where this
// runs, so do they (the build without them is LMM_SIMD=NONE).
bool runs_wasm() noexcept { return true; }

// LMM_ENABLED(M) is 1 when the macro M is defined to 1 (as -DM defines it), else 0, and can sit
// inside another macro's expansion, where #ifdef cannot.
#define LMM_ENABLED_PLACEHOLDER_1 0,
#define LMM_SECOND_ARG(a, b, ...) b
// NOLINTNEXTLINE(bugprone-macro-parentheses): the argument must paste into an argument list
#define LMM_ENABLED_SELECT(with_comma) LMM_SECOND_ARG(with_comma 1, 0, 0)
#define LMM_ENABLED_PASTE(value) LMM_ENABLED_SELECT(LMM_ENABLED_PLACEHOLDER_##value)
#define LMM_ENABLED(macro) LMM_ENABLED_PASTE(macro)

struct PathRow {
  KernelPath path;
  const char* name;
  bool compiled;            // its kernels are in this build
  bool (*runs)() noexcept;  // this CPU and OS run it
};

// kernels/paths.def, in order of preference (worst first).
constexpr PathRow kPaths[] = {
// NOLINTNEXTLINE(bugprone-macro-parentheses): `runs` names a function
#define LMM_KERNEL_PATH(Id, value, name, have, runs) {KernelPath::Id, name, LMM_ENABLED(have) == 1, &runs},
#include "kernels/paths.def"
#undef LMM_KERNEL_PATH
};

// The public enum keeps explicit values (ABI): it must agree with the table.
#define LMM_KERNEL_PATH(Id, value, name, have, runs) \
  static_assert(static_cast<int>(KernelPath::Id) == (value), "kernel_path.h and kernels/paths.def disagree on " #Id);
#include "kernels/paths.def"
#undef LMM_KERNEL_PATH

const PathRow* find_row(KernelPath path) noexcept {
  for (const PathRow& row : kPaths)
    if (row.path == path) return &row;
  return nullptr;
}

}  // namespace

const char* kernel_path_name(KernelPath path) noexcept {
  if (path == KernelPath::Auto) return "auto";
  const PathRow* row = find_row(path);
  return row ? row->name : "unknown";
}

bool parse_kernel_path(std::string_view name, KernelPath* out) noexcept {
  std::string lower;
  for (char ch : name) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
  // Names compare with their dots left out too: "sse41" is "sse4.1".
  const auto undotted = [](std::string_view s) {
    std::string r;
    for (char ch : s)
      if (ch != '.') r.push_back(ch);
    return r;
  };
  if (lower == "auto") {
    *out = KernelPath::Auto;
    return true;
  }
  for (const PathRow& row : kPaths) {
    if (lower == row.name || lower == undotted(row.name)) {
      *out = row.path;
      return true;
    }
  }
  return false;
}

bool kernel_path_available(KernelPath path) noexcept {
  const PathRow* row = find_row(path);
  return row != nullptr && row->compiled && row->runs();
}

std::vector<KernelPath> available_kernel_paths() {
  std::vector<KernelPath> paths;
  for (const PathRow& row : kPaths)
    if (kernel_path_available(row.path)) paths.push_back(row.path);
  return paths;
}

KernelPath default_kernel_path() noexcept {
  if (const char* env = std::getenv("LMM_ARCH")) {
    KernelPath p;
    if (parse_kernel_path(env, &p) && (p == KernelPath::Auto || kernel_path_available(p))) {
      if (p != KernelPath::Auto) return p;
    }
  }
  KernelPath best = KernelPath::Scalar;
  for (const PathRow& row : kPaths)
    if (kernel_path_available(row.path)) best = row.path;
  return best;
}

namespace detail {

const KernelSet* kernel_set(KernelPath path) noexcept {
  switch (path) {
    // A path not compiled names its kernel_set_<Id>() only in a discarded statement, which needs
    // no definition.
#define LMM_KERNEL_PATH(Id, value, name, have, runs) \
  case KernelPath::Id:                               \
    if constexpr (LMM_ENABLED(have) == 1) {          \
      return &kernel_set_##Id();                     \
    } else {                                         \
      return nullptr;                                \
    }
#include "kernels/paths.def"
#undef LMM_KERNEL_PATH
    case KernelPath::Auto: break;
  }
  return nullptr;
}

}  // namespace detail
}  // namespace lmm
