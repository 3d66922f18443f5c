// WebAssembly SIMD128 kernels (emscripten, -msimd128). Debian's xsimd (8.1) has no WebAssembly
// architecture, but emscripten's <smmintrin.h> maps every SSE4.1 intrinsic onto SIMD128 (with
// -msse4.1 beside -msimd128): the float kernels are xsimd's sse4_1 ones on top of those. The int8
// dot product is written in SIMD128 itself: SSE's pmaddubsw has no SIMD128 instruction (emscripten
// emulates it in eight, and the SSE4.1 path's step adds two psignb and a pmaddwd), while two
// i32x4.dot_i16x8, of the even and of the odd bytes, are exact and take seven in all.
// This file is compiled only for wasm32, where no x86 path is, so Kernels<xsimd::sse4_1> is
// defined once.
#include "kernels/kernels_i8_impl.hpp"
#include "kernels/kernels_impl.hpp"
#include "kernels/search_simd_impl.hpp"

#include <wasm_simd128.h>

namespace lmm::detail {

template <>
struct FloatTuning<xsimd::sse4_1> : FloatTuningDefaults {
  // Measured under node 20 (V8) on x86-64, decompress_frame + decode of a float 59 -> 512 -> 338
  // decompressor, eight processes each: 8 accumulators (the default) 14.2-17.4 us, 12 8.9 or 14
  // (by the process), 4 9.3-9.9 us.
  static constexpr int kSingleAccumulators = 4;
};

// The default 8 accumulators measured best for the int8 59 -> 512 -> 338 single pose (10.8-11.0
// us in eight processes; 4: 11.3-11.5, 16: 11.0-11.2).
struct OpsWasm : OpsDefaults<xsimd::sse4_1> {
  static constexpr int kBatchRegs = 4;
  // Each int32 lane: the sum of its four byte products. As int16 lanes, the even bytes
  // sign-extended are (v << 8) >> 8 and the odd ones v >> 8; dot_i16x8 multiplies int16 lanes and
  // adds neighbouring pairs, which are the lane's bytes 0 and 2 (even) or 1 and 3 (odd). x's
  // shifts (the same four bytes in every lane) are hoisted out of the loops over w.
  static V dot(V acc, V x, V w) noexcept {
    const v128_t x_even = wasm_i16x8_shr(wasm_i16x8_shl(x, 8), 8), x_odd = wasm_i16x8_shr(x, 8);
    const v128_t w_even = wasm_i16x8_shr(wasm_i16x8_shl(w, 8), 8), w_odd = wasm_i16x8_shr(w, 8);
    return wasm_i32x4_add(acc,
                          wasm_i32x4_add(wasm_i32x4_dot_i16x8(x_even, w_even), wasm_i32x4_dot_i16x8(x_odd, w_odd)));
  }
  static void store_q(V v, std::uint8_t* dst, bool) noexcept {
    const v128_t w16 = wasm_i16x8_narrow_i32x4(v, v);
    const std::int32_t bytes = wasm_i32x4_extract_lane(wasm_i8x16_narrow_i16x8(w16, w16), 0);
    std::memcpy(dst, &bytes, 4);
  }
};

template struct Kernels<xsimd::sse4_1>;
template struct KernelsI8<OpsWasm>;

const KernelSet& kernel_set_WASM() noexcept {
  static const KernelSet set =
      make_set<Kernels<xsimd::sse4_1>, KernelsI8<OpsWasm>, SearchKernelsSimd<xsimd::sse4_1>>(KernelPath::WASM);
  return set;
}

}  // namespace lmm::detail
