// SSE2 float kernels; compiled with this instruction set's flags only (see lib/CMakeLists.txt).
#define LMM_SINGLE_ACCUMULATORS 8
#define LMM_BATCH_ROWS 3
#define LMM_BATCH_REGS 4
#define LMM_PREFETCH_ROWS 4
#include "kernels/kernels_impl.hpp"

namespace lmm::detail {
template struct Kernels<xsimd::sse2>;
}  // namespace lmm::detail
