// Run-time choice of the kernel path: what this build compiled (LMM_HAVE_<ISA>) intersected with
// what this CPU and its operating system support.
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <string>

#include "kernels/kernels.h"
#include "lmm/kernel_path.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#if defined(__aarch64__) && defined(__linux__)
#include <sys/auxv.h>
#endif

#if defined(LMM_HAVE_SSE2) || defined(LMM_HAVE_SSE41) || defined(LMM_HAVE_AVX2) || defined(LMM_HAVE_AVX512) || \
    defined(LMM_HAVE_NEON) || defined(LMM_HAVE_NEON64)  // xsimd's arch tags
#include <xsimd/xsimd.hpp>
#endif

namespace lmm::detail {
#if defined(LMM_HAVE_SSE2)
extern template struct Kernels<xsimd::sse2>;
#endif
#if defined(LMM_HAVE_SSE41)
extern template struct Kernels<xsimd::sse4_1>;
struct OpsSse41;
extern template struct KernelsI8<OpsSse41>;
#endif
#if defined(LMM_HAVE_AVX2)
extern template struct Kernels<xsimd::fma3<xsimd::avx2>>;
struct OpsAvx2;
extern template struct KernelsI8<OpsAvx2>;
#endif
#if defined(LMM_HAVE_AVXVNNI)
struct OpsAvxVnni;
extern template struct KernelsI8<OpsAvxVnni>;
#endif
#if defined(LMM_HAVE_AVX512)
extern template struct Kernels<xsimd::avx512bw>;
struct OpsAvx512Bw;
extern template struct KernelsI8<OpsAvx512Bw>;
#endif
#if defined(LMM_HAVE_AVX512VNNI)
struct OpsAvx512Vnni;
extern template struct KernelsI8<OpsAvx512Vnni>;
#endif
#if defined(LMM_HAVE_NEON)
extern template struct Kernels<xsimd::neon>;
struct OpsNeon;
extern template struct KernelsI8<OpsNeon>;
#endif
#if defined(LMM_HAVE_NEON64)
extern template struct Kernels<xsimd::neon64>;
struct OpsNeon64;
extern template struct KernelsI8<OpsNeon64>;
#endif
#if defined(LMM_HAVE_NEONDOT)
struct OpsNeonDot;
extern template struct KernelsI8<OpsNeonDot>;
#endif
}  // namespace lmm::detail

namespace lmm {
namespace {

struct CpuFeatures {
  bool sse2 = false, sse41 = false, avx2_fma = false, avxvnni = false;
  bool avx512 = false, avx512vnni = false, neon = false, neondot = false;
};

CpuFeatures detect_cpu() noexcept {
  CpuFeatures f;
#if defined(__x86_64__) || defined(__i386__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return f;
  f.sse2 = (d >> 26) & 1;
  f.sse41 = (c >> 19) & 1;
  const bool fma = (c >> 12) & 1;
  const bool osxsave = (c >> 27) & 1;
  const bool avx = (c >> 28) & 1;
  // The OS must save the wider registers on context switches (XCR0), not only the CPU have them.
  unsigned long long xcr0 = 0;
  if (osxsave) {
    unsigned lo = 0, hi = 0;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    xcr0 = (static_cast<unsigned long long>(hi) << 32) | lo;
  }
  const bool os_ymm = (xcr0 & 0x6) == 0x6;
  const bool os_zmm = (xcr0 & 0xE6) == 0xE6;
  if (__get_cpuid_max(0, nullptr) >= 7) {
    __cpuid_count(7, 0, a, b, c, d);
    const bool avx2 = (b >> 5) & 1;
    const bool avx512f = (b >> 16) & 1, avx512dq = (b >> 17) & 1, avx512cd = (b >> 28) & 1;
    const bool avx512bw = (b >> 30) & 1, avx512vl = (b >> 31) & 1;
    const bool avx512vnni = (c >> 11) & 1;
    __cpuid_count(7, 1, a, b, c, d);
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

bool cpu_runs(KernelPath path) noexcept {
  const CpuFeatures& f = cpu();
  switch (path) {
    case KernelPath::Scalar: return true;
    case KernelPath::SSE2: return f.sse2;
    case KernelPath::SSE41: return f.sse41;
    case KernelPath::AVX2: return f.avx2_fma;
    case KernelPath::AVXVNNI: return f.avxvnni;
    case KernelPath::AVX512: return f.avx512;
    case KernelPath::AVX512VNNI: return f.avx512vnni;
    case KernelPath::NEON: return f.neon;
    case KernelPath::NEONDOT: return f.neondot;
    case KernelPath::Auto: return false;
  }
  return false;
}

constexpr KernelPath kAllPaths[] = {KernelPath::Scalar,     KernelPath::SSE2,    KernelPath::SSE41,
                                    KernelPath::AVX2,       KernelPath::AVXVNNI, KernelPath::AVX512,
                                    KernelPath::AVX512VNNI, KernelPath::NEON,    KernelPath::NEONDOT};

}  // namespace

const char* kernel_path_name(KernelPath path) noexcept {
  switch (path) {
    case KernelPath::Auto: return "auto";
    case KernelPath::Scalar: return "scalar";
    case KernelPath::SSE2: return "sse2";
    case KernelPath::SSE41: return "sse4.1";
    case KernelPath::AVX2: return "avx2";
    case KernelPath::AVXVNNI: return "avxvnni";
    case KernelPath::AVX512: return "avx512";
    case KernelPath::AVX512VNNI: return "avx512vnni";
    case KernelPath::NEON: return "neon";
    case KernelPath::NEONDOT: return "neondot";
  }
  return "unknown";
}

bool parse_kernel_path(std::string_view name, KernelPath* out) noexcept {
  std::string lower;
  for (char ch : name) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
  for (KernelPath p : kAllPaths) {
    if (lower == kernel_path_name(p)) {
      *out = p;
      return true;
    }
  }
  if (lower == "auto") {
    *out = KernelPath::Auto;
    return true;
  }
  if (lower == "sse41") {
    *out = KernelPath::SSE41;
    return true;
  }
  return false;
}

bool kernel_path_available(KernelPath path) noexcept {
  return path != KernelPath::Auto && detail::kernel_set(path) != nullptr && cpu_runs(path);
}

std::vector<KernelPath> available_kernel_paths() {
  std::vector<KernelPath> paths;
  for (KernelPath p : kAllPaths)
    if (kernel_path_available(p)) paths.push_back(p);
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
  for (KernelPath p : kAllPaths)
    if (kernel_path_available(p)) best = p;
  return best;
}

namespace detail {

namespace {

// A path's table: its float kernels F (Kernels<Arch>) and int8 kernels I (KernelsI8<Ops>).
template <class F, class I>
KernelSet make_set(KernelPath path) {
  return KernelSet{
      path, F::block_panels, &F::dense_single, &F::dense_batch, I::block_panels, &I::dense_single, &I::dense_batch};
}

}  // namespace

const KernelSet* kernel_set(KernelPath path) noexcept {
  switch (path) {
    case KernelPath::Scalar: {
      static const KernelSet set = make_set<Kernels<ScalarArch>, KernelsI8<ScalarI8>>(path);
      return &set;
    }
#if defined(LMM_HAVE_SSE2)
    case KernelPath::SSE2: {
      static const KernelSet set = make_set<Kernels<xsimd::sse2>, KernelsI8<ScalarI8>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_SSE41)
    case KernelPath::SSE41: {
      static const KernelSet set = make_set<Kernels<xsimd::sse4_1>, KernelsI8<OpsSse41>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_AVX2)
    case KernelPath::AVX2: {
      static const KernelSet set = make_set<Kernels<xsimd::fma3<xsimd::avx2>>, KernelsI8<OpsAvx2>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_AVX2) && defined(LMM_HAVE_AVXVNNI)
    case KernelPath::AVXVNNI: {
      static const KernelSet set = make_set<Kernels<xsimd::fma3<xsimd::avx2>>, KernelsI8<OpsAvxVnni>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_AVX512)
    case KernelPath::AVX512: {
      static const KernelSet set = make_set<Kernels<xsimd::avx512bw>, KernelsI8<OpsAvx512Bw>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_AVX512) && defined(LMM_HAVE_AVX512VNNI)
    case KernelPath::AVX512VNNI: {
      static const KernelSet set = make_set<Kernels<xsimd::avx512bw>, KernelsI8<OpsAvx512Vnni>>(path);
      return &set;
    }
#endif
#if defined(LMM_HAVE_NEON64)
    case KernelPath::NEON: {
      static const KernelSet set = make_set<Kernels<xsimd::neon64>, KernelsI8<OpsNeon64>>(path);
      return &set;
    }
#if defined(LMM_HAVE_NEONDOT)
    case KernelPath::NEONDOT: {
      static const KernelSet set = make_set<Kernels<xsimd::neon64>, KernelsI8<OpsNeonDot>>(path);
      return &set;
    }
#endif
#elif defined(LMM_HAVE_NEON)
    case KernelPath::NEON: {
      static const KernelSet set = make_set<Kernels<xsimd::neon>, KernelsI8<OpsNeon>>(path);
      return &set;
    }
#endif
    default: return nullptr;
  }
}

}  // namespace detail
}  // namespace lmm
