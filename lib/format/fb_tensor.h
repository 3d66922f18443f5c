// A file's FlatBuffers tensor as the runtime's plain view of it, heap-free: the full loader
// (format/validate.cpp) and the micro runtime (lib/micro/run.cpp) both read tensors through it.
#pragma once

#include "format/tensor_view.h"
#include "lmm/types.h"
#include "lmm_generated.h"

namespace lmm::detail {

// The runtime's dtype of a stored one.
inline DType to_dtype(fb::DType d) noexcept {
  switch (d) {
    case fb::DType_F16: return DType::F16;
    case fb::DType_I8: return DType::I8;
    case fb::DType_I4: return DType::I4;
    case fb::DType_F32: break;
  }
  return DType::F32;
}

// The view of a checked tensor `t` in place: its dtype, shape, the vector its dtype uses, and
// its per-column scales and offsets (null when absent).
inline TensorView tensor_view(const fb::Tensor* t) noexcept {
  TensorView v;
  v.dtype = to_dtype(t->dtype());
  v.rows = t->rows();
  v.cols = t->cols();
  switch (t->dtype()) {
    case fb::DType_F32: v.data = t->f32()->data(); break;
    case fb::DType_F16: v.data = t->f16()->data(); break;
    case fb::DType_I8:
    case fb::DType_I4: v.data = t->i8()->data(); break;
  }
  v.scales = t->scales() ? t->scales()->data() : nullptr;
  v.offsets = t->offsets() ? t->offsets()->data() : nullptr;
  return v;
}

}  // namespace lmm::detail
