// AVX-512 float kernels; compiled with this instruction set's flags only (see lib/CMakeLists.txt).
#define LMM_SINGLE_ACCUMULATORS 8
#define LMM_BATCH_ROWS 12
#define LMM_BATCH_REGS 2
#define LMM_PREFETCH_ROWS 4
#include "kernels/kernels_impl.hpp"

namespace lmm::detail {
template struct Kernels<xsimd::avx512bw>;
}  // namespace lmm::detail
