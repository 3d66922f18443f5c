// A per-frame tensor of the database read in place from the file bytes, and the one reader of
// its rows. Heap-free: the full runtime (format/model_impl.h, decompress.cpp) and the micro
// runtime (lib/micro, no heap) share it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "kernels/int8_rules.h"
#include "lmm/types.h"
#include "util/half.h"

namespace lmm::detail {

struct TensorView {
  DType dtype = DType::F32;
  std::uint32_t rows = 0, cols = 0;
  const void* data = nullptr;      // float, uint16 (half) or int8, row-major
  const float* scales = nullptr;   // per column, quantised dtypes
  const float* offsets = nullptr;  // per column, may be null
  bool present() const noexcept { return data != nullptr; }
};

// Copies row `frame` (< t.rows) of `t` into dst (t.cols floats) as float: value = offset +
// scale * q for the quantised dtypes.
inline void read_row(const TensorView& t, std::uint32_t frame, float* dst) noexcept {
  const std::size_t base = std::size_t(frame) * t.cols;
  switch (t.dtype) {
    case DType::F32: std::memcpy(dst, static_cast<const float*>(t.data) + base, t.cols * sizeof(float)); return;
    case DType::F16: {
      const auto* h = static_cast<const std::uint16_t*>(t.data) + base;
      for (std::uint32_t c = 0; c < t.cols; ++c) dst[c] = half_to_float(h[c]);
      return;
    }
    case DType::I8: {
      const auto* q = static_cast<const std::int8_t*>(t.data) + base;
      for (std::uint32_t c = 0; c < t.cols; ++c)
        dst[c] = (t.offsets ? t.offsets[c] : 0.0f) + t.scales[c] * static_cast<float>(q[c]);
      return;
    }
    case DType::I4: {
      const auto* q = static_cast<const std::uint8_t*>(t.data) + std::size_t(frame) * ((t.cols + 1) / 2);
      for (std::uint32_t c = 0; c < t.cols; ++c) {
        dst[c] = (t.offsets ? t.offsets[c] : 0.0f) + t.scales[c] * static_cast<float>(int4_at(q, c));
      }
      return;
    }
  }
}

}  // namespace lmm::detail
