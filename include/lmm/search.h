// Basic motion matching's search: the database frame whose features x are nearest a query x^,
// in the matcher's normalised space (each feature segment divided by its standard deviation over
// the database, then by its matcher weight from schemas/layouts.json), as the reference
// implementation's database.h. The index is built once per database (it allocates); a search
// never allocates and may run on any number of threads at once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include "lmm/export.h"

#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm {

struct SearchIndexOptions {
  // How the index stores the normalised features: F32, F16 or I8 (per-dimension scale). The
  // distances of the quantised storages are those of the stored values, exactly.
  DType storage = DType::F32;
  // Frames this close to the end of their clip are never returned: a match there would run out
  // of animation before the next search (the reference's ignore_range_end).
  std::uint32_t ignore_clip_end = 20;
};

// How search() looks: every frame, or only the blocks of 16 and 64 frames whose bounding boxes
// can hold a nearer one. Both give the same frame and cost, to the bit.
enum class SearchMethod { BruteForce, BoundingBoxes };

struct SearchQuery {
  // The query x^, feature_size values in the model's x layout (not normalised).
  Span<const float> features;
  // The frame playing now, or -1: a search only returns another frame if it is strictly nearer
  // than this one, and skips frames within `ignore_surrounding` of it in the same clip.
  std::int64_t current_frame = -1;
  std::uint32_t ignore_surrounding = 20;
};

struct SearchResult {
  std::int64_t frame = -1;          // the best frame, or current_frame when none is nearer (-1: nothing searchable)
  float cost = 0.0f;                // its squared normalised distance to the query (0 when frame is -1)
  std::uint64_t frames_tested = 0;  // rows whose distance was computed (brute force: all of them)
};

class LMM_API SearchIndex {
 public:
  // Normalises and stores the database features x of `model` (raw.lmm or model.lmm), in blocks
  // of 16 frames with their bounding boxes, for the model's kernel path. MissingData without a
  // database x; InvalidArgument for an unknown storage; InvalidModel for an x segment without a
  // matcher weight in schemas/layouts.json or for overlapping clips (a database without clips is
  // one clip); Unsupported past 1024 features (a query's target lives on the stack).
  static Result<SearchIndex> build(const Model& model, const SearchIndexOptions& options = {});

  SearchIndex(SearchIndex&&) noexcept;
  SearchIndex& operator=(SearchIndex&&) noexcept;
  ~SearchIndex();

  // The database's frames (every one is stored; only the valid ones can be returned).
  std::uint32_t frames() const noexcept;
  // Values per query: the model's feature_size().
  std::uint32_t feature_size() const noexcept;
  // How the normalised features are stored (SearchIndexOptions::storage).
  DType storage() const noexcept;
  // Bytes the index holds (features, boxes, masks, normalisation).
  std::size_t bytes() const noexcept;
  // The normalisation: normalised x[i] = (x[i] - mean[i]) * inverse_scale[i].
  Span<const float> mean() const noexcept;
  Span<const float> inverse_scale() const noexcept;

  struct Impl;

 private:
  explicit SearchIndex(std::unique_ptr<Impl> impl) noexcept;
  friend Status search(const SearchIndex&, const SearchQuery&, SearchMethod, SearchResult&) noexcept;
  std::unique_ptr<Impl> impl_;
};

// The nearest searchable frame to query.features. Searchable: valid (see ignore_clip_end) and,
// when current_frame >= 0, not within ignore_surrounding frames of it in its clip (|f - current|
// <= ignore_surrounding). The lowest frame wins ties. InvalidArgument for a query of the wrong
// size or with NaN/inf values or a current_frame below -1, OutOfRange for a current_frame past
// the database; `result` is only written on success.
LMM_API Status search(const SearchIndex& index, const SearchQuery& query, SearchMethod method,
                      SearchResult& result) noexcept;

}  // namespace lmm
