// The kernel interface: one table of function pointers per instruction-set path. Each path's
// bodies live in kernels_impl.hpp, compiled once per instruction set in its own translation unit
// (kernels_<isa>.cpp) with that set's compiler flags; only this header is seen by the dispatcher.
#pragma once

#include <cstddef>
#include <cstdint>

#include "kernels/packed.h"
#include "lmm/kernel_path.h"

namespace lmm::detail {

// out[0 .. outputs_padded) = act(W in + b). `nonzero` has room for layer.inputs indices.
using DenseSingleFn = void (*)(const PackedDense& layer, const float* in, float* out, std::uint32_t* nonzero);
// rows x inputs (row stride in_stride floats) -> rows x outputs_padded (row stride out_stride).
using DenseBatchFn = void (*)(const PackedDense& layer, const float* in, std::size_t in_stride, float* out,
                              std::size_t out_stride, std::size_t rows);

// int8: quantises the float input (`quantised` has room for rows x inputs_padded bytes), runs the
// integer product, and writes float outputs; bit-identical on every path.
using DenseI8SingleFn = void (*)(const PackedDenseI8& layer, const float* in, float* out, std::uint8_t* quantised);
using DenseI8BatchFn = void (*)(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                                std::size_t out_stride, std::size_t rows, std::uint8_t* quantised);

// The matching search's distances (lmm/search.h): the 16 frames of one block of stored features,
// dimension-major (block[d * 16 + lane]), to `target`: per lane, acc = 0, then for d in order
// diff = v - target[d]; acc = acc + weight[d] * (diff * diff); out16[lane] = acc. The same
// operations in the same order on every path (no fused multiply-add), so the distances are
// bit-identical on all of them. f16 blocks hold IEEE half bits, i8 blocks signed bytes.
constexpr std::uint32_t kSearchLanes = 16;
using BlockDistancesF32Fn = void (*)(const float* block, std::uint32_t dims, const float* target, const float* weight,
                                     float* out16);
using BlockDistancesF16Fn = void (*)(const std::uint16_t* block, std::uint32_t dims, const float* target,
                                     const float* weight, float* out16);
using BlockDistancesI8Fn = void (*)(const std::int8_t* block, std::uint32_t dims, const float* target,
                                    const float* weight, float* out16);

// Lower bounds of 16 boxes at once: box[d * 32 + lane] is box lane's low end in dimension d,
// box[d * 32 + 16 + lane] its high end; per lane, acc = 0, then for d in order
// gap = max(max(lo - target[d], target[d] - hi), 0); acc = acc + weight[d] * (gap * gap). Rounding
// is monotone, so for any point v inside a box this is at most the block distance of v, exactly.
using BoxBoundsFn = void (*)(const float* box, std::uint32_t dims, const float* target, const float* weight,
                             float* out16);

// Whether all n values are finite (every result of every call is checked: lib/network.h).
using AllFiniteFn = bool (*)(const float* v, std::size_t n);
// The same for any path: the exponent bits tested without a branch, so the loop vectorises
// (the scalar path's all_finite, and the argument checks').
bool all_finite_portable(const float* v, std::size_t n) noexcept;

struct KernelSet {
  KernelPath path;
  std::uint32_t block_panels;  // the weight layout these kernels stream (kernels/packed.h)
  DenseSingleFn dense_single;
  DenseBatchFn dense_batch;
  std::uint32_t block_panels_i8;
  DenseI8SingleFn dense_i8_single;
  DenseI8BatchFn dense_i8_batch;
  BlockDistancesF32Fn block_distances_f32;
  BlockDistancesF16Fn block_distances_f16;
  BlockDistancesI8Fn block_distances_i8;
  BoxBoundsFn box_bounds;
  AllFiniteFn all_finite;
};

// int8 kernels of one path; Ops is the instruction set's dot-product step (kernels_i8_impl.hpp).
template <class Ops>
struct KernelsI8 {
  static const std::uint32_t block_panels;
  static void dense_single(const PackedDenseI8& layer, const float* in, float* out, std::uint8_t* quantised);
  static void dense_batch(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                          std::size_t out_stride, std::size_t rows, std::uint8_t* quantised);
};

// nullptr when the path is not compiled into this build.
const KernelSet* kernel_set(KernelPath path) noexcept;

// Each compiled path's table, defined by its kernels_<isa>.cpp (the one place that says which
// float and int8 kernels make up the path): kernel_set_Scalar(), kernel_set_AVX2(), ...
#define LMM_KERNEL_PATH(Id, value, name, have, runs) const KernelSet& kernel_set_##Id() noexcept;
#include "kernels/paths.def"
#undef LMM_KERNEL_PATH

// Per-instruction-set kernels; Arch is an xsimd architecture tag, or ScalarArch.
struct ScalarArch {};

template <class Arch>
struct Kernels {
  static const std::uint32_t block_panels;
  static void dense_single(const PackedDense& layer, const float* in, float* out, std::uint32_t* nonzero);
  static void dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride, float* out,
                          std::size_t out_stride, std::size_t rows);
  static bool all_finite(const float* v, std::size_t n);
};

namespace {

// A path's table from its float kernels F (Kernels<Arch>), int8 kernels I (KernelsI8<Ops>) and
// search distances S (SearchKernels, kernels/search_impl.hpp, compiled in the path's own TU).
// In an anonymous namespace, like every helper the per-instruction-set files share: each TU
// keeps its own copy, compiled with its own flags.
template <class F, class I, class S>
KernelSet make_set(KernelPath path) noexcept {
  return KernelSet{path,
                   F::block_panels,
                   &F::dense_single,
                   &F::dense_batch,
                   I::block_panels,
                   &I::dense_single,
                   &I::dense_batch,
                   &S::block_distances_f32,
                   &S::block_distances_f16,
                   &S::block_distances_i8,
                   &S::box_bounds,
                   &F::all_finite};
}

}  // namespace

}  // namespace lmm::detail

namespace lmm::detail {
template <>
const std::uint32_t Kernels<ScalarArch>::block_panels;

struct ScalarI8 {};
template <>
const std::uint32_t KernelsI8<ScalarI8>::block_panels;
template <>
void KernelsI8<ScalarI8>::dense_single(const PackedDenseI8& layer, const float* in, float* out,
                                       std::uint8_t* quantised);
template <>
void KernelsI8<ScalarI8>::dense_batch(const PackedDenseI8& layer, const float* in, std::size_t in_stride, float* out,
                                      std::size_t out_stride, std::size_t rows, std::uint8_t* quantised);
template <>
void Kernels<ScalarArch>::dense_single(const PackedDense& layer, const float* in, float* out, std::uint32_t* nonzero);
template <>
void Kernels<ScalarArch>::dense_batch(const PackedDense& layer, const float* in, std::size_t in_stride, float* out,
                                      std::size_t out_stride, std::size_t rows);
template <>
bool Kernels<ScalarArch>::all_finite(const float* v, std::size_t n);
}  // namespace lmm::detail
