// SSE2 float kernels; compiled with this instruction set's flags only (see lib/CMakeLists.txt).
#ifndef LMM_SINGLE_ACCUMULATORS
#define LMM_SINGLE_ACCUMULATORS 8
#endif
#ifndef LMM_BATCH_ROWS
#define LMM_BATCH_ROWS 3
#endif
#ifndef LMM_BATCH_REGS
#define LMM_BATCH_REGS 4
#endif
#ifndef LMM_PREFETCH_ROWS
#define LMM_PREFETCH_ROWS 4
#endif
#include "kernels/kernels_impl.hpp"

namespace lmm::detail {
template struct Kernels<xsimd::sse2>;
}  // namespace lmm::detail
