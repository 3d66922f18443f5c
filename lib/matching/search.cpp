// Basic motion matching's search (lmm/search.h): the index normalises the database features x
// once, stores them in blocks of 16 frames (dimension-major, so a block's 16 distances are
// vertical SIMD operations in the kernel path's block_distances_*), and keeps a bounding box of
// the searchable frames of every block of 16 and of 64 frames. A search scans the blocks in frame
// order with a strict `<`, so the lowest frame of equal cost wins; the bounding-box search skips
// only blocks whose lower bound cannot beat the best so far, hence its result is brute force's to
// the bit.
#include "lmm/search.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "format/model_access.h"
#include "lmm/decompress.h"
#include "matching/matcher.h"
#include "util/aligned.h"
#include "util/bits.h"
#include "util/half.h"

namespace lmm {

namespace {

constexpr std::uint32_t kLanes = detail::kSearchLanes;  // frames per small block
constexpr std::uint32_t kSmallPerLarge = 4;             // small blocks per large block (64 frames)
// The query's target lives on the stack (a search never allocates): this bounds feature_size.
constexpr std::uint32_t kMaxDims = 1024;
// Box bounds are exact lower bounds of the distances computed in the same order (rounding is
// monotone), so no slack is needed; this one costs nothing and keeps a block brute force could
// pick from from ever being skipped should the two ever be evaluated differently.
constexpr float kBoundSlack = 1.0f - 1e-5f;
// The trainer's floor on a segment's standard deviation (fit.matcher_scale's group_std).
constexpr double kStdFloor = 1e-8;

std::size_t element_bytes(DType storage) noexcept {
  switch (storage) {
    case DType::F32: return sizeof(float);
    case DType::F16: return sizeof(std::uint16_t);
    case DType::I8: return sizeof(std::int8_t);
    case DType::I4: break;
  }
  return 0;
}

}  // namespace

struct SearchIndex::Impl {
  std::uint32_t frames = 0, dims = 0, blocks = 0, large_blocks = 0;
  DType storage = DType::F32;
  const detail::KernelSet* kernels = nullptr;
  std::vector<float> mean, inverse_scale;
  // Per dimension, the kernels' weight: 1 for float storages; I8: s_d^2 with quant_scale s_d, so
  // that w_d (q_d - t_d)^2 is the distance of the stored value q_d s_d to the query.
  std::vector<float> weight, quant_scale;
  // blocks x dims x 16 values of the storage type (padding lanes are zero).
  detail::AlignedVector<std::uint8_t> data;
  std::size_t block_bytes = 0;
  // Bit l of valid[b]: frame 16 b + l may be returned (in a clip, not within ignore_clip_end of
  // its end). Padding lanes are 0.
  std::vector<std::uint16_t> valid;
  // The boxes of the valid frames of every small (16-frame) and large (64-frame) block in the
  // storage domain (I8: the integers; F16: the half values as floats), grouped 16 boxes at a time
  // for the box_bounds kernel: group[d][lo 16 lanes, hi 16 lanes]. A box without valid frames
  // (and the padding of the last group) is [+inf, -inf]: its bound is +inf, never searched.
  std::vector<float> small_boxes, large_boxes;
  // The clips as disjoint [start, end) ranges sorted by start, for ignore_surrounding.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> clips;

  const std::uint8_t* block(std::uint32_t b) const noexcept { return data.data() + std::size_t(b) * block_bytes; }

  void distances(std::uint32_t b, const float* target, float* out16) const noexcept {
    // Through void: every block starts at a multiple of its element size (data is 64-aligned).
    const void* p = block(b);
    switch (storage) {
      case DType::F32:
        kernels->block_distances_f32(static_cast<const float*>(p), dims, target, weight.data(), out16);
        return;
      case DType::F16:
        kernels->block_distances_f16(static_cast<const std::uint16_t*>(p), dims, target, weight.data(), out16);
        return;
      case DType::I8:
        kernels->block_distances_i8(static_cast<const std::int8_t*>(p), dims, target, weight.data(), out16);
        return;
      case DType::I4: break;
    }
  }

  // The clip holding `frame`, or nullptr.
  const std::pair<std::uint32_t, std::uint32_t>* clip_of(std::uint32_t frame) const noexcept {
    auto it =
        std::upper_bound(clips.begin(), clips.end(), frame,
                         [](std::uint32_t f, const std::pair<std::uint32_t, std::uint32_t>& c) { return f < c.first; });
    if (it == clips.begin()) return nullptr;
    --it;
    return frame < it->second ? &*it : nullptr;
  }
};

namespace {

using Impl = SearchIndex::Impl;

// The normalisation: per-dimension mean; per segment, the RMS of the centred values over all its
// dimensions and frames plus the trainer's floor, divided by the segment's matcher weight.
Status normalisation(const Model& model, const std::vector<float>& x, Impl& ix) {
  const std::uint32_t n = ix.frames, dims = ix.dims;
  std::vector<double> mean(dims, 0.0);
  for (std::uint32_t f = 0; f < n; ++f)
    for (std::uint32_t d = 0; d < dims; ++d) mean[d] += x[std::size_t(f) * dims + d];
  ix.mean.resize(dims);
  for (std::uint32_t d = 0; d < dims; ++d) {
    mean[d] /= n;
    ix.mean[d] = static_cast<float>(mean[d]);
  }
  ix.inverse_scale.assign(dims, 0.0f);
  std::vector<float> weights(dims);
  if (Status st = detail::matcher_weights(model.x_layout(), "search", weights); !st) return st;
  std::vector<bool> covered(dims, false);
  for (const Segment& s : model.x_layout().segments) {
    if (s.offset + s.size > dims || s.size == 0)
      return Status(ErrorCode::InvalidModel,
                    "x segment '" + s.name + "' lies outside the " + std::to_string(dims) + " features");
    double sum = 0.0;
    for (std::uint32_t f = 0; f < n; ++f)
      for (std::uint32_t d = s.offset; d < s.offset + s.size; ++d) {
        const double c = double(x[std::size_t(f) * dims + d]) - mean[d];
        sum += c * c;
      }
    const double std = std::sqrt(sum / (double(n) * s.size)) + kStdFloor;
    for (std::uint32_t d = s.offset; d < s.offset + s.size; ++d) {
      if (covered[d])
        return Status(ErrorCode::InvalidModel,
                      "x segment '" + s.name + "' overlaps another at feature " + std::to_string(d));
      covered[d] = true;
      ix.inverse_scale[d] = static_cast<float>(double(weights[d]) / std);
    }
  }
  for (std::uint32_t d = 0; d < dims; ++d)
    if (!covered[d])
      return Status(ErrorCode::InvalidModel,
                    "feature " + std::to_string(d) + " of x is in no segment: the search cannot weight it");
  return Status::success();
}

// The clips sorted and checked disjoint (no clips: the whole database is one), and the valid mask.
Status clips_and_masks(const Model& model, std::uint32_t ignore_clip_end, Impl& ix) {
  for (const Clip& c : model.database().clips) ix.clips.emplace_back(c.start, c.end);
  if (ix.clips.empty()) ix.clips.emplace_back(0u, ix.frames);
  std::sort(ix.clips.begin(), ix.clips.end());
  for (std::size_t i = 1; i < ix.clips.size(); ++i)
    if (ix.clips[i].first < ix.clips[i - 1].second)
      return Status(ErrorCode::InvalidModel,
                    "database clips [" + std::to_string(ix.clips[i - 1].first) + ", " +
                        std::to_string(ix.clips[i - 1].second) + ") and [" + std::to_string(ix.clips[i].first) + ", " +
                        std::to_string(ix.clips[i].second) + ") overlap: the search needs disjoint clips");
  ix.valid.assign(ix.blocks, 0);
  for (const auto& c : ix.clips) {
    if (c.second - c.first <= ignore_clip_end) continue;
    for (std::uint32_t f = c.first; f < c.second - ignore_clip_end; ++f)
      ix.valid[f / kLanes] = static_cast<std::uint16_t>(ix.valid[f / kLanes] | (1u << (f % kLanes)));
  }
  return Status::success();
}

// Stores the normalised rows (already in `norm`, frames x dims) in the storage type.
void store(const std::vector<float>& norm, Impl& ix) {
  const std::uint32_t dims = ix.dims;
  ix.weight.assign(dims, 1.0f);
  if (ix.storage == DType::I8) {
    // Per dimension s_d = max |v| / 127 (1 for an all-zero dimension): q = round(v / s_d).
    ix.quant_scale.assign(dims, 1.0f);
    for (std::uint32_t d = 0; d < dims; ++d) {
      float amax = 0.0f;
      for (std::uint32_t f = 0; f < ix.frames; ++f) amax = std::max(amax, std::fabs(norm[std::size_t(f) * dims + d]));
      ix.quant_scale[d] = amax > 0.0f ? amax / 127.0f : 1.0f;
      ix.weight[d] = ix.quant_scale[d] * ix.quant_scale[d];
    }
  }
  ix.block_bytes = std::size_t(dims) * kLanes * element_bytes(ix.storage);
  ix.data.assign(std::size_t(ix.blocks) * ix.block_bytes, 0);
  for (std::uint32_t f = 0; f < ix.frames; ++f) {
    std::uint8_t* block = ix.data.data() + std::size_t(f / kLanes) * ix.block_bytes;
    const std::uint32_t lane = f % kLanes;
    for (std::uint32_t d = 0; d < dims; ++d) {
      const float v = norm[std::size_t(f) * dims + d];
      const std::size_t at = std::size_t(d) * kLanes + lane;
      switch (ix.storage) {
        case DType::F32: std::memcpy(block + at * sizeof(float), &v, sizeof v); break;
        case DType::F16: {
          const std::uint16_t h = detail::float_to_half_search(v);
          std::memcpy(block + at * sizeof h, &h, sizeof h);
          break;
        }
        case DType::I8: {
          const long q = std::lround(v / ix.quant_scale[d]);
          block[at] = static_cast<std::uint8_t>(static_cast<std::int8_t>(std::clamp(q, -127L, 127L)));
          break;
        }
        case DType::I4: break;
      }
    }
  }
}

// The stored value of lane `lane`, dimension d, of block b, as the kernels read it.
float stored(const Impl& ix, std::uint32_t b, std::uint32_t d, std::uint32_t lane) noexcept {
  const std::uint8_t* p = ix.block(b) + (std::size_t(d) * kLanes + lane) * element_bytes(ix.storage);
  switch (ix.storage) {
    case DType::F32: {
      float v;
      std::memcpy(&v, p, sizeof v);
      return v;
    }
    case DType::F16: {
      std::uint16_t h;
      std::memcpy(&h, p, sizeof h);
      return detail::half_to_float(h);
    }
    case DType::I8: return static_cast<float>(static_cast<std::int8_t>(*p));
    case DType::I4: break;
  }
  return 0.0f;
}

// Box `i`'s low end in dimension d inside its group of 16 (the high end is 16 floats on).
inline float* box_low(std::vector<float>& groups, std::uint32_t dims, std::uint32_t i, std::uint32_t d) noexcept {
  return groups.data() + (std::size_t(i / kLanes) * dims + d) * 2 * kLanes + i % kLanes;
}

void boxes(Impl& ix) {
  const std::uint32_t dims = ix.dims;
  const float inf = std::numeric_limits<float>::infinity();
  auto reset = [&](std::vector<float>& groups, std::uint32_t count) {
    const std::uint32_t n = (count + kLanes - 1) / kLanes;
    groups.resize(std::size_t(n) * dims * 2 * std::size_t(kLanes));
    for (std::size_t i = 0; i < groups.size(); i += 2 * std::size_t(kLanes)) {
      std::fill_n(groups.begin() + static_cast<std::ptrdiff_t>(i), kLanes, inf);
      std::fill_n(groups.begin() + static_cast<std::ptrdiff_t>(i + kLanes), kLanes, -inf);
    }
  };
  reset(ix.small_boxes, ix.blocks);
  reset(ix.large_boxes, ix.large_blocks);
  for (std::uint32_t b = 0; b < ix.blocks; ++b) {
    for (std::uint32_t lane = 0; lane < kLanes; ++lane) {
      if (!(ix.valid[b] & (1u << lane))) continue;
      for (std::uint32_t d = 0; d < dims; ++d) {
        const float v = stored(ix, b, d, lane);
        float* small = box_low(ix.small_boxes, dims, b, d);
        float* large = box_low(ix.large_boxes, dims, b / kSmallPerLarge, d);
        small[0] = std::min(small[0], v);
        small[kLanes] = std::max(small[kLanes], v);
        large[0] = std::min(large[0], v);
        large[kLanes] = std::max(large[kLanes], v);
      }
    }
  }
}

// Whether a box's lower bound (box_bounds) cannot beat `best`. The bound never exceeds the
// distance of a point inside the box computed in the same order (rounding is monotone), so no
// slack is needed; kBoundSlack only makes the test more conservative.
inline bool cannot_beat(float bound, float best) noexcept { return bound * kBoundSlack >= best; }

// Frames of block b in [first, last] (inclusive; empty when first > last) as lane bits.
std::uint32_t lanes_in(std::uint32_t b, std::int64_t first, std::int64_t last) noexcept {
  const std::int64_t start = std::int64_t(b) * kLanes;
  const std::int64_t lo = std::max(first, start), hi = std::min(last, start + kLanes - 1);
  if (lo > hi) return 0;
  const std::uint32_t count = static_cast<std::uint32_t>(hi - lo + 1);
  const std::uint32_t run = count >= 32 ? 0xFFFFFFFFu : (1u << count) - 1u;
  return run << static_cast<std::uint32_t>(lo - start);
}

// Frames of block b the search may return, given the surrounding window [skip_first, skip_last].
inline std::uint32_t candidates(const Impl& ix, std::uint32_t b, std::int64_t skip_first,
                                std::int64_t skip_last) noexcept {
  return ix.valid[b] & ~lanes_in(b, skip_first, skip_last) & 0xFFFFu;
}

// Lanes of one computed block against the best so far, in frame order with a strict `<`.
inline void take_best(std::uint32_t b, std::uint32_t mask, const float* out16, float& best,
                      std::int64_t& frame) noexcept {
  while (mask) {
    const std::uint32_t lane = detail::count_trailing_zeros(mask);
    if (out16[lane] < best) {
      best = out16[lane];
      frame = std::int64_t(b) * kLanes + lane;
    }
    mask &= mask - 1u;
  }
}

inline std::uint64_t real_lanes(const Impl& ix, std::uint32_t b) noexcept {
  return std::min<std::uint64_t>(kLanes, std::uint64_t(ix.frames) - std::uint64_t(b) * kLanes);
}

}  // namespace

Result<SearchIndex> SearchIndex::build(const Model& model, const SearchIndexOptions& options) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "SearchIndex::build"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(model);
  if (element_bytes(options.storage) == 0)
    return Status(ErrorCode::InvalidArgument, std::string("search index storage ") + dtype_name(options.storage) +
                                                  " is not supported (float32, float16 or int8)");
  if (!m.db_x.present() || m.database.frames == 0)
    return Status(ErrorCode::MissingData, m.name + ": the model has no database features x to search");
  if (m.kernels == nullptr) return Status(ErrorCode::Unsupported, m.name + ": the model has no kernel path");
  auto ix = std::make_unique<Impl>();
  ix->frames = m.database.frames;
  ix->dims = m.x_layout.size;
  ix->storage = options.storage;
  ix->kernels = m.kernels;
  if (ix->dims == 0 || ix->dims > kMaxDims)
    return Status(ErrorCode::Unsupported, m.name + ": " + std::to_string(ix->dims) +
                                              " features; the search takes 1 to " + std::to_string(kMaxDims));
  ix->blocks = (ix->frames + kLanes - 1) / kLanes;
  ix->large_blocks = (ix->blocks + kSmallPerLarge - 1) / kSmallPerLarge;

  const std::uint32_t dims = ix->dims;
  std::vector<float> x(std::size_t(ix->frames) * dims);
  for (std::uint32_t f = 0; f < ix->frames; ++f) {
    const Status st = database_features(model, f, Span<float>(x.data() + std::size_t(f) * dims, dims));
    if (!st) return st;
  }
  Status st = normalisation(model, x, *ix);
  if (!st) return st;
  st = clips_and_masks(model, options.ignore_clip_end, *ix);
  if (!st) return st;
  // Normalised in place, with the same float expression a query goes through.
  for (std::uint32_t f = 0; f < ix->frames; ++f)
    for (std::uint32_t d = 0; d < dims; ++d) {
      float& v = x[std::size_t(f) * dims + d];
      v = (v - ix->mean[d]) * ix->inverse_scale[d];
    }
  store(x, *ix);
  boxes(*ix);
  return SearchIndex(std::move(ix));
}

SearchIndex::SearchIndex(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
SearchIndex::SearchIndex(SearchIndex&&) noexcept = default;
SearchIndex& SearchIndex::operator=(SearchIndex&&) noexcept = default;
SearchIndex::~SearchIndex() = default;

std::uint32_t SearchIndex::frames() const noexcept { return impl_->frames; }
std::uint32_t SearchIndex::feature_size() const noexcept { return impl_->dims; }
DType SearchIndex::storage() const noexcept { return impl_->storage; }

std::size_t SearchIndex::bytes() const noexcept {
  const Impl& ix = *impl_;
  return sizeof(Impl) + ix.data.size() +
         (ix.mean.size() + ix.inverse_scale.size() + ix.weight.size() + ix.quant_scale.size() + ix.small_boxes.size() +
          ix.large_boxes.size()) *
             sizeof(float) +
         ix.valid.size() * sizeof(std::uint16_t) + ix.clips.size() * sizeof(ix.clips[0]);
}

Span<const float> SearchIndex::mean() const noexcept { return Span<const float>(impl_->mean.data(), impl_->dims); }
Span<const float> SearchIndex::inverse_scale() const noexcept {
  return Span<const float>(impl_->inverse_scale.data(), impl_->dims);
}

Status search(const SearchIndex& index, const SearchQuery& query, SearchMethod method, SearchResult& result) noexcept {
  const Impl& ix = *index.impl_;
  const std::uint32_t dims = ix.dims;
  // Error messages allocate; only the successful path promises not to.
  if (query.features.size() != dims)
    return Status(ErrorCode::InvalidArgument, "search query has " + std::to_string(query.features.size()) +
                                                  " features, the index " + std::to_string(dims));
  for (std::uint32_t d = 0; d < dims; ++d)
    if (!std::isfinite(query.features[d]))
      return Status(ErrorCode::InvalidArgument, "search query feature " + std::to_string(d) + " is not finite");
  if (query.current_frame < -1)
    return Status(ErrorCode::InvalidArgument,
                  "search current_frame " + std::to_string(query.current_frame) + " is negative (-1 for none)");
  if (query.current_frame >= std::int64_t(ix.frames))
    return Status(ErrorCode::OutOfRange, "search current_frame " + std::to_string(query.current_frame) +
                                             " is past the database's " + std::to_string(ix.frames) + " frames");
  if (method != SearchMethod::BruteForce && method != SearchMethod::BoundingBoxes)
    return Status(ErrorCode::InvalidArgument, "unknown search method");

  // The query in the storage domain: normalised as the database was; I8: divided by s_d.
  alignas(64) float target[kMaxDims];
  for (std::uint32_t d = 0; d < dims; ++d) {
    const float n = (query.features[d] - ix.mean[d]) * ix.inverse_scale[d];
    target[d] = ix.storage == DType::I8 ? n / ix.quant_scale[d] : n;
  }

  alignas(64) float out[kLanes];
  float best = std::numeric_limits<float>::infinity();
  std::int64_t frame = -1;
  // The surrounding window of current_frame within its clip (empty: first > last).
  std::int64_t skip_first = 1, skip_last = 0;
  if (query.current_frame >= 0) {
    const std::uint32_t c = static_cast<std::uint32_t>(query.current_frame);
    ix.distances(c / kLanes, target, out);
    best = out[c % kLanes];
    frame = query.current_frame;
    if (const auto* clip = ix.clip_of(c)) {
      skip_first = std::max<std::int64_t>(clip->first, query.current_frame - query.ignore_surrounding);
      skip_last =
          std::min<std::int64_t>(std::int64_t(clip->second) - 1, query.current_frame + query.ignore_surrounding);
    }
  }

  std::uint64_t tested = 0;
  if (method == SearchMethod::BruteForce) {
    for (std::uint32_t b = 0; b < ix.blocks; ++b) {
      ix.distances(b, target, out);
      tested += real_lanes(ix, b);
      take_best(b, candidates(ix, b, skip_first, skip_last), out, best, frame);
    }
  } else {
    // 16 large boxes' bounds at a time; a small group's 16 bounds when one of its large blocks
    // survives. The bounds do not depend on `best`: each is compared with the best of its turn.
    const float* weight = ix.weight.data();
    alignas(64) float large_bounds[kLanes], small_bounds[kLanes];
    std::uint32_t small_group = std::numeric_limits<std::uint32_t>::max();
    const std::size_t group_floats = std::size_t(dims) * 2 * kLanes;
    for (std::uint32_t lg = 0; lg * kLanes < ix.large_blocks; ++lg) {
      ix.kernels->box_bounds(ix.large_boxes.data() + lg * group_floats, dims, target, weight, large_bounds);
      const std::uint32_t g_end = std::min(ix.large_blocks, (lg + 1) * kLanes);
      for (std::uint32_t g = lg * kLanes; g < g_end; ++g) {
        if (cannot_beat(large_bounds[g % kLanes], best)) continue;
        const std::uint32_t end = std::min(ix.blocks, (g + 1) * kSmallPerLarge);
        for (std::uint32_t b = g * kSmallPerLarge; b < end; ++b) {
          const std::uint32_t mask = candidates(ix, b, skip_first, skip_last);
          if (!mask) continue;
          if (b / kLanes != small_group) {
            small_group = b / kLanes;
            ix.kernels->box_bounds(ix.small_boxes.data() + small_group * group_floats, dims, target, weight,
                                   small_bounds);
          }
          if (cannot_beat(small_bounds[b % kLanes], best)) continue;
          ix.distances(b, target, out);
          tested += real_lanes(ix, b);
          take_best(b, mask, out, best, frame);
        }
      }
    }
  }
  result.frame = frame;
  result.cost = frame >= 0 ? best : 0.0f;
  result.frames_tested = tested;
  return Status::success();
}

}  // namespace lmm
