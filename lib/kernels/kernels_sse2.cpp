// SSE2 kernels: float, and the scalar int8 kernels; compiled with this instruction set's flags
// only (see lib/CMakeLists.txt).
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::sse2> : FloatTuningDefaults {};

template struct Kernels<xsimd::sse2>;

const KernelSet& kernel_set_SSE2() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::sse2>, KernelsI8<ScalarI8>, SearchKernelsSimd<xsimd::sse2>>(KernelPath::SSE2);
  return set;
}

}  // namespace lmm::detail
