// Pose corrections (schemas/lmm.fbs, Corrections): the loader's checks, and the addition of a
// frame's corrections (one or more entries, in order) to its decompressed pose, as
// train/lmm_train/corrections.py adds them.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "format/bounds.h"
#include "format/model_impl.h"
#include "format/validate_util.h"
#include "kernels/int8_rules.h"

namespace lmm::detail {

namespace {
constexpr const char* kWhat = "database y_corrections";
}  // namespace

Status check_corrections(const fb::Corrections* c, std::uint32_t frames, std::uint32_t y_size, CorrectionsInfo* info,
                         CorrectionsView* view) {
  const std::uint64_t n = length(c->frames());
  if (length(c->scales()) != n)
    return invalid(kWhat, ": has ", length(c->scales()), " scales for ", n, " frames, expected one each");
  if (length(c->values()) != n * y_size)
    return invalid(kWhat, ": has ", length(c->values()), " values, expected ", n * y_size, " (", n, " frames x ",
                   y_size, ")");
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto k = static_cast<flatbuffers::uoffset_t>(i);
    const std::uint32_t f = c->frames()->Get(k);
    if (f >= frames) return invalid(kWhat, ": frame ", f, " is past the database's ", frames);
    if (i > 0 && f < c->frames()->Get(k - 1))
      return invalid(kWhat, ": frames must ascend; ", f, " follows ", c->frames()->Get(k - 1));
    const float s = c->scales()->Get(k);
    if (!(std::isfinite(s) && s > 0.0f && s <= kMaxCorrectionScale))
      return invalid(kWhat, ": scale ", i, " is ", s, ", expected a positive number up to ", kMaxCorrectionScale);
  }
  if (length(c->column_scales()) != y_size)
    return invalid(kWhat, ": has ", length(c->column_scales()), " column scales, expected ", y_size);
  for (std::uint32_t k = 0; k < y_size; ++k) {
    const float s = c->column_scales()->Get(k);
    if (!(std::isfinite(s) && s > 0.0f && s <= kMaxCorrectionScale))
      return invalid(kWhat, ": column scale ", k, " is ", s, ", expected a positive number up to ",
                     kMaxCorrectionScale);
  }
  const std::int8_t* values = c->values() ? c->values()->data() : nullptr;
  for (std::uint64_t i = 0; i < n * y_size; ++i)
    if (values[i] < -kInt8Max) return invalid(kWhat, ": value ", i, " is ", int{values[i]}, ", expected -127 to 127");
  if (n == 0) return Status::success();
  view->frames = c->frames()->data();
  view->scales = c->scales()->data();
  view->column_scales = c->column_scales()->data();
  view->values = c->values()->data();
  view->count = static_cast<std::uint32_t>(n);
  view->cols = y_size;
  info->present = true;
  info->entries = view->count;
  info->frames = 1;
  for (std::uint32_t i = 1; i < view->count; ++i) info->frames += view->frames[i] != view->frames[i - 1];
  info->bytes = std::size_t(n) * (sizeof(std::uint32_t) + sizeof(float) + y_size) + y_size * sizeof(float);
  return Status::success();
}

void correct_pose(const CorrectionsView& c, std::uint32_t frame, float* y) noexcept {
  if (c.count == 0) return;
  const std::uint32_t* end = c.frames + c.count;
  for (const std::uint32_t* it = std::lower_bound(c.frames, end, frame); it != end && *it == frame; ++it) {
    const std::size_t i = std::size_t(it - c.frames);
    const float s = c.scales[i];
    const std::int8_t* q = c.values + i * c.cols;
    for (std::uint32_t k = 0; k < c.cols; ++k) y[k] = y[k] + (s * c.column_scales[k]) * static_cast<float>(q[k]);
  }
}

}  // namespace lmm::detail
