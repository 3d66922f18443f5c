// Latents at key frames (schemas/lmm.fbs, LatentKeys): the loader's checks and what it derives
// once (every key's frame, the clip edges, each dimension's bit offset), and the read of one
// frame's latent, which follows train/lmm_train/keys.py operation for operation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "format/bounds.h"
#include "format/model_impl.h"
#include "format/validate_util.h"

namespace lmm::detail {

static_assert(static_cast<int>(fb::Interpolation_MAX) == static_cast<int>(Interpolation::Hermite),
              "Interpolation and the schema's differ");

namespace {

constexpr const char* kWhat = "database z_keys";

// The keys of a uniform stride: each clip's start, every stride-th frame after it, its last
// frame. The clips must cover the frames in order, so every frame lies between two keys.
Status stride_keys(std::uint32_t stride, std::uint32_t frames, const std::vector<Clip>& clips,
                   std::vector<std::uint32_t>& out) {
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    if (clips[i].start != next)
      return invalid(kWhat, ": stride keys need clips that cover every frame in order; clip ", i, " starts at ",
                     clips[i].start, ", expected ", next);
    for (std::uint64_t f = clips[i].start; f < clips[i].end; f += stride) out.push_back(std::uint32_t(f));
    if (out.back() != clips[i].end - 1) out.push_back(clips[i].end - 1);
    next = clips[i].end;
  }
  if (next != frames)
    return invalid(kWhat, ": stride keys need clips that cover every frame; they end at ", next, " of ", frames);
  return Status::success();
}

// The keys of a mask: the set bits, which must include the first and last frame and every clip's.
Status mask_keys(const flatbuffers::Vector<std::uint8_t>* mask, std::uint32_t frames, const std::vector<Clip>& clips,
                 std::vector<std::uint32_t>& out) {
  const std::uint64_t bytes = (std::uint64_t(frames) + 7) / 8;
  if (length(mask) != bytes)
    return invalid(kWhat, ": stride 0 and a mask of ", length(mask), " bytes, expected ", bytes,
                   " (one bit per frame)");
  for (std::uint32_t f = 0; f < frames; ++f)
    if ((mask->Get(f / 8) >> (f % 8)) & 1u) out.push_back(f);
  if (frames % 8 != 0 && (mask->Get(frames / 8) >> (frames % 8)) != 0)
    return invalid(kWhat, ": the mask marks frames past the database's ", frames);
  auto is_key = [&](std::uint32_t f) { return (mask->Get(f / 8) >> (f % 8)) & 1u; };
  if (frames > 0 && !(is_key(0) && is_key(frames - 1)))
    return invalid(kWhat, ": the first and the last frame must be keys");
  for (std::size_t i = 0; i < clips.size(); ++i)
    if (!(is_key(clips[i].start) && is_key(clips[i].end - 1)))
      return invalid(kWhat, ": clip ", i, "'s first and last frame must be keys");
  return Status::success();
}

std::size_t key_index(const KeysView& k, std::uint32_t frame) noexcept {
  return std::size_t(std::upper_bound(k.key_frame.begin(), k.key_frame.end(), frame) - k.key_frame.begin()) - 1;
}

// The n-bit unsigned field at `bit` (n <= 8, so it spans at most two bytes; the validated size
// holds every field, so a second byte past the end is never needed).
std::uint32_t read_bits(const std::uint8_t* data, std::size_t size, std::uint64_t bit, std::uint32_t n) noexcept {
  if (n == 0) return 0;
  const std::size_t byte = std::size_t(bit >> 3);
  std::uint32_t v = data[byte];
  if (byte + 1 < size) v |= std::uint32_t(data[byte + 1]) << 8;
  return (v >> (bit & 7u)) & ((1u << n) - 1u);
}

}  // namespace

Status check_latent_keys(const fb::LatentKeys* k, std::uint32_t frames, std::uint32_t z_size,
                         const std::vector<Clip>& clips, LatentKeysInfo* info, KeysView* view) {
  if (z_size == 0) return invalid(kWhat, ": present, but the model's z_size is 0");
  if (int(k->interpolation()) < 0 || k->interpolation() > fb::Interpolation_MAX)
    return invalid(kWhat, ": interpolation ", int(k->interpolation()), " is unknown (update lmm?)");
  if (length(k->bits()) != z_size) return invalid(kWhat, ": has ", length(k->bits()), " bit widths, expected ", z_size);
  if (length(k->scales()) != z_size || length(k->offsets()) != z_size)
    return invalid(kWhat, ": has ", length(k->scales()), " scales and ", length(k->offsets()), " offsets, expected ",
                   z_size, " each");
  std::uint32_t per_key = 0;
  for (std::uint32_t d = 0; d < z_size; ++d) {
    const std::uint32_t b = k->bits()->Get(d);
    const float s = k->scales()->Get(d), o = k->offsets()->Get(d);
    if (b > kMaxKeyBits) return invalid(kWhat, ": dimension ", d, " has ", b, " bits, expected 0 to ", kMaxKeyBits);
    if (!(std::isfinite(s) && s > 0.0f))
      return invalid(kWhat, ": scale ", d, " is ", s, ", expected a positive finite number");
    const double top = double(o) + double(s) * double((1u << b) - 1u);
    if (!(std::fabs(double(o)) <= kMaxLatentMagnitude && std::fabs(top) <= kMaxLatentMagnitude))
      return invalid(kWhat, ": dimension ", d, " spans ", o, " to ", top, ", expected values within +-",
                     kMaxLatentMagnitude);
    view->bit_offset.push_back(per_key);
    per_key += b;
  }
  std::vector<std::uint32_t>& key_frame = view->key_frame;
  Status st = k->stride() > 0 ? stride_keys(k->stride(), frames, clips, key_frame)
                              : mask_keys(k->mask(), frames, clips, key_frame);
  if (!st) return st;
  const std::uint64_t data_bytes = (std::uint64_t(key_frame.size()) * per_key + 7) / 8;
  if (length(k->data()) != data_bytes)
    return invalid(kWhat, ": has ", length(k->data()), " bytes of values, expected ", data_bytes, " (",
                   key_frame.size(), " keys of ", per_key, " bits)");
  view->clip_edge.assign(key_frame.size(), 0);
  for (const Clip& c : clips) {
    view->clip_edge[key_index(*view, c.start)] |= KeysView::kClipFirst;
    view->clip_edge[key_index(*view, c.end - 1)] |= KeysView::kClipLast;
  }
  view->interpolation = static_cast<Interpolation>(k->interpolation());
  view->dims = z_size;
  view->bits_per_key = per_key;
  view->bits = k->bits()->data();
  view->scales = k->scales()->data();
  view->offsets = k->offsets()->data();
  view->data = k->data()->data();
  view->data_size = k->data()->size();
  info->present = true;
  info->stride = k->stride();
  info->interpolation = view->interpolation;
  info->keys = static_cast<std::uint32_t>(key_frame.size());
  info->bits_per_key = per_key;
  info->bits.assign(k->bits()->begin(), k->bits()->end());
  info->bytes = std::size_t(data_bytes) + z_size * (1 + 2 * sizeof(float)) + std::size_t(length(k->mask()));
  return Status::success();
}

void keyed_latent(const KeysView& k, std::uint32_t frame, float* dst) noexcept {
  const std::size_t last = k.key_frame.size() - 1;
  const std::size_t i1 = key_index(k, frame);
  const std::size_t i2 = k.key_frame[i1] == frame ? i1 : std::min(i1 + 1, last);
  const double k1 = k.key_frame[i1], k2 = k.key_frame[i2], h = k2 - k1;
  const double s = h > 0 ? (double(frame) - k1) / h : 0.0;
  std::size_t idx[4] = {i1, i1, i2, i2};
  float w[4] = {0.0f, static_cast<float>(1 - s), static_cast<float>(s), 0.0f};
  if (k.interpolation == Interpolation::Hermite) {
    const bool has0 = !(k.clip_edge[i1] & KeysView::kClipFirst) && i1 > 0;
    const bool has3 = !(k.clip_edge[i2] & KeysView::kClipLast) && i2 < last;
    if (has0) idx[0] = i1 - 1;
    if (has3) idx[3] = i2 + 1;
    const double a1 = has0 ? h / (k2 - double(k.key_frame[idx[0]])) : 1.0;
    const double a2 = has3 ? h / (double(k.key_frame[idx[3]]) - k1) : 1.0;
    const double s2 = s * s, s3 = s * s * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    w[0] = static_cast<float>(-h10 * a1);
    w[1] = static_cast<float>(h00 - h11 * a2);
    w[2] = static_cast<float>(h10 * a1 + h01);
    w[3] = static_cast<float>(h11 * a2);
  }
  for (std::uint32_t d = 0; d < k.dims; ++d) {
    float v[4];
    for (int j = 0; j < 4; ++j) {
      if (j > 0 && idx[j] == idx[j - 1]) {
        v[j] = v[j - 1];
        continue;
      }
      const std::uint64_t bit = std::uint64_t(idx[j]) * k.bits_per_key + k.bit_offset[d];
      v[j] = k.offsets[d] + k.scales[d] * static_cast<float>(read_bits(k.data, k.data_size, bit, k.bits[d]));
    }
    float out = w[0] * v[0];
    for (int j = 1; j < 4; ++j) out = out + w[j] * v[j];
    dst[d] = out;
  }
}

}  // namespace lmm::detail
