// The matching search (lmm/search.h): the normalisation is the trainer's rule with the table's
// matcher weights; on every kernel path and storage, bounding boxes give brute force's frame and
// cost to the bit, every path gives the scalar path's bits, and brute force is the nearest
// frame of a double-precision reference over the stored values; clip ends, the surrounding
// window, the current frame and ties follow the documented rules; misuse is refused, and a
// search neither allocates nor minds other threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <thread>

#include "test_util.h"

// Counting allocator hook (alloc_hook.cpp): every operator new in this process counts.
std::size_t lmm_test_allocations() noexcept;

using namespace lmm;

namespace {

constexpr std::uint32_t kFrames = 3000;
constexpr std::uint32_t kClipEnd = 20;

// Clips of uneven lengths with a gap (frames 1450..1499 are in no clip) and one clip shorter
// than ignore_clip_end (nothing in it is searchable).
const std::vector<tools::ClipSpec> kClips = {
    {"a", 0, 700}, {"b", 700, 1013}, {"c", 1013, 1450}, {"d", 1500, 1515}, {"e", 1515, 3000}};

// A small model whose database x moves smoothly within each clip (random walks, a different
// scale per segment), as motion features do: the bounding boxes then have something to prune.
tools::ModelSpec search_spec(unsigned seed, std::uint32_t frames = kFrames) {
  tools::ModelSpec s = test::small_spec(seed, 4, 3, {8}, frames);
  s.clips = frames == kFrames ? kClips : std::vector<tools::ClipSpec>{{"all", 0, frames}};
  std::mt19937 rng(seed);
  std::normal_distribution<float> step(0.0f, 0.05f);
  std::vector<float>& x = s.db_x->f32;
  const std::uint32_t dims = s.x_size;
  std::vector<float> scale(dims);
  for (const tools::SegmentSpec& seg : s.x_segments)
    for (std::uint32_t d = seg.offset; d < seg.offset + seg.size; ++d) scale[d] = 0.1f + float(seg.offset % 5);
  std::vector<float> v(dims);
  for (std::uint32_t f = 0; f < frames; ++f) {
    bool starts = f == 0;
    for (const tools::ClipSpec& c : s.clips) starts = starts || c.start == f;
    for (std::uint32_t d = 0; d < dims; ++d) {
      v[d] = starts ? std::uniform_real_distribution<float>(-1.0f, 1.0f)(rng) : v[d] + step(rng);
      x[std::size_t(f) * dims + d] = v[d] * scale[d];
    }
  }
  return s;
}

// The trainer's table (schemas/layouts.json), written out again as this test's oracle.
const std::map<std::string, double> kWeights = {{"left_foot_position", 0.75}, {"right_foot_position", 0.75},
                                                {"left_foot_velocity", 1.0},  {"right_foot_velocity", 1.0},
                                                {"hip_velocity", 1.0},        {"trajectory_position", 1.0},
                                                {"trajectory_direction", 1.5}};

std::vector<float> row_of(const Model& m, std::uint32_t f) {
  std::vector<float> x(m.feature_size());
  EXPECT_TRUE(database_features(m, f, x).ok());
  return x;
}

// The search index's float16: nearest half (ties to even, as nearbyint in the default rounding
// mode), saturated at 65504, magnitudes below 2^-14 stored as zero (lmm/search.h's rule).
float to_index_half(float v) {
  const double a = std::fabs(double(v));
  if (a < std::ldexp(1.0, -14)) return 0.0f;
  int e;
  std::frexp(a, &e);  // a = m 2^e, m in [0.5, 1): the half's ulp is 2^(e - 11)
  const double ulp = std::ldexp(1.0, e - 11);
  const double r = std::min(std::nearbyint(a / ulp) * ulp, 65504.0);
  return static_cast<float>(v < 0 ? -r : r);
}

// A double-precision search over the values the index stores (recomputed here from the
// database and the index's normalisation), with the documented rules.
struct Reference {
  const Model& m;
  const SearchIndex& ix;
  std::uint32_t clip_end;
  std::vector<double> stored;  // frames x dims, the stored values in normalised units
  std::vector<int> clip;       // per frame, its clip's index or -1
  std::vector<bool> valid;

  Reference(const Model& model, const SearchIndex& index, std::uint32_t ignore_clip_end)
      : m(model), ix(index), clip_end(ignore_clip_end) {
    const std::uint32_t n = ix.frames(), dims = ix.feature_size();
    std::vector<float> norm(std::size_t(n) * dims), amax(dims, 0.0f);
    for (std::uint32_t f = 0; f < n; ++f) {
      const std::vector<float> x = row_of(m, f);
      for (std::uint32_t d = 0; d < dims; ++d) {
        const float v = (x[d] - ix.mean()[d]) * ix.inverse_scale()[d];
        norm[std::size_t(f) * dims + d] = v;
        amax[d] = std::max(amax[d], std::fabs(v));
      }
    }
    stored.resize(norm.size());
    for (std::size_t i = 0; i < norm.size(); ++i) {
      const std::uint32_t d = static_cast<std::uint32_t>(i % dims);
      switch (ix.storage()) {
        case DType::I8: {
          const float s = amax[d] > 0.0f ? amax[d] / 127.0f : 1.0f;
          const long q = std::max(-127L, std::min(127L, std::lround(norm[i] / s)));
          stored[i] = double(q) * double(s);
          break;
        }
        case DType::F16: stored[i] = to_index_half(norm[i]); break;
        default: stored[i] = norm[i]; break;
      }
    }
    clip.assign(n, -1);
    valid.assign(n, false);
    const auto& clips = m.database().clips;
    for (std::size_t c = 0; c < clips.size(); ++c)
      for (std::uint32_t f = clips[c].start; f < clips[c].end; ++f) {
        clip[f] = static_cast<int>(c);
        valid[f] = f + clip_end < clips[c].end;
      }
  }

  double cost(const std::vector<float>& q, std::uint32_t f) const {
    const std::uint32_t dims = ix.feature_size();
    double sum = 0.0;
    for (std::uint32_t d = 0; d < dims; ++d) {
      const double t = double((q[d] - ix.mean()[d]) * ix.inverse_scale()[d]);
      const double diff = stored[std::size_t(f) * dims + d] - t;
      sum += diff * diff;
    }
    return sum;
  }

  std::pair<std::int64_t, double> search(const std::vector<float>& q, std::int64_t current,
                                         std::uint32_t surrounding) const {
    std::int64_t best_frame = current;
    double best = current >= 0 ? cost(q, static_cast<std::uint32_t>(current)) : std::numeric_limits<double>::infinity();
    for (std::uint32_t f = 0; f < ix.frames(); ++f) {
      if (!valid[f]) continue;
      if (current >= 0 && clip[f] == clip[current] && std::llabs(std::int64_t(f) - current) <= surrounding) continue;
      const double c = cost(q, f);
      if (c < best) {
        best = c;
        best_frame = f;
      }
    }
    return {best_frame, best};
  }
};

// Queries: random vectors in the database's range, and database rows plus a little noise.
std::vector<std::vector<float>> make_queries(const Model& m, std::mt19937& rng, int random, int rows) {
  std::vector<std::vector<float>> out;
  const std::uint32_t dims = m.feature_size();
  std::vector<float> lo(dims, 1e30f), hi(dims, -1e30f);
  for (std::uint32_t f = 0; f < m.database().frames; f += 7) {
    const std::vector<float> x = row_of(m, f);
    for (std::uint32_t d = 0; d < dims; ++d) lo[d] = std::min(lo[d], x[d]), hi[d] = std::max(hi[d], x[d]);
  }
  for (int i = 0; i < random; ++i) {
    std::vector<float> q(dims);
    for (std::uint32_t d = 0; d < dims; ++d) q[d] = std::uniform_real_distribution<float>(lo[d], hi[d])(rng);
    out.push_back(q);
  }
  std::uniform_int_distribution<std::uint32_t> frame(0, m.database().frames - 1);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  for (int i = 0; i < rows; ++i) {
    std::vector<float> q = row_of(m, frame(rng));
    for (std::uint32_t d = 0; d < dims; ++d) q[d] += noise(rng) * (hi[d] - lo[d]);
    out.push_back(q);
  }
  return out;
}

SearchResult run_search(const SearchIndex& ix, const std::vector<float>& q, SearchMethod method,
                        std::int64_t current = -1, std::uint32_t surrounding = 20) {
  SearchQuery query;
  query.features = Span<const float>(q.data(), q.size());
  query.current_frame = current;
  query.ignore_surrounding = surrounding;
  SearchResult r;
  const Status st = search(ix, query, method, r);
  EXPECT_TRUE(st.ok()) << st.message();
  return r;
}

std::uint32_t bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

Result<SearchIndex> build_index(const Model& m, DType storage, std::uint32_t clip_end = kClipEnd) {
  SearchIndexOptions o;
  o.storage = storage;
  o.ignore_clip_end = clip_end;
  return SearchIndex::build(m, o);
}

const DType kStorages[] = {DType::F32, DType::F16, DType::I8};

}  // namespace

TEST(Search, NormalisationIsTheTrainersRuleWithTheTablesWeights) {
  auto m = test::load_spec(search_spec(3));
  ASSERT_TRUE(m.ok()) << m.status().message();
  auto ix = SearchIndex::build(*m);
  ASSERT_TRUE(ix.ok()) << ix.status().message();
  const std::uint32_t n = m->database().frames, dims = m->feature_size();
  ASSERT_EQ(ix->frames(), n);
  ASSERT_EQ(ix->feature_size(), dims);
  EXPECT_EQ(ix->storage(), DType::F32);
  std::vector<double> mean(dims, 0.0);
  for (std::uint32_t f = 0; f < n; ++f) {
    const std::vector<float> x = row_of(*m, f);
    for (std::uint32_t d = 0; d < dims; ++d) mean[d] += x[d];
  }
  for (double& v : mean) v /= n;
  for (std::uint32_t d = 0; d < dims; ++d) EXPECT_NEAR(ix->mean()[d], mean[d], 1e-6 * (1.0 + std::fabs(mean[d])));
  ASSERT_EQ(m->x_layout().segments.size(), kWeights.size());
  for (const Segment& s : m->x_layout().segments) {
    double sum = 0.0;
    for (std::uint32_t f = 0; f < n; ++f) {
      const std::vector<float> x = row_of(*m, f);
      for (std::uint32_t d = s.offset; d < s.offset + s.size; ++d) sum += (x[d] - mean[d]) * (x[d] - mean[d]);
    }
    const double std = std::sqrt(sum / (double(n) * s.size)) + 1e-8;
    for (std::uint32_t d = s.offset; d < s.offset + s.size; ++d)
      EXPECT_NEAR(ix->inverse_scale()[d], kWeights.at(s.name) / std, 1e-5 * kWeights.at(s.name) / std) << s.name;
  }
  EXPECT_GT(ix->bytes(), std::size_t(n) * dims * sizeof(float));
}

// The core property: on every path and storage, bounding boxes == brute force to the bit, every
// path == the scalar path to the bit, and brute force is the reference's nearest frame.
TEST(Search, BoundingBoxesEqualBruteForceOnEveryPathAndStorageAndMatchTheReference) {
  const tools::ModelSpec spec = search_spec(7);
  auto scalar_model = test::load_spec(spec, LoadOptions{KernelPath::Scalar, true});
  ASSERT_TRUE(scalar_model.ok()) << scalar_model.status().message();
  std::mt19937 rng(11);
  const auto queries = make_queries(*scalar_model, rng, 12, 28);
  std::uniform_int_distribution<std::int64_t> frame(0, kFrames - 1);
  std::vector<std::int64_t> currents(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) currents[i] = i % 3 == 0 ? -1 : frame(rng);
  const std::vector<KernelPath> paths = available_kernel_paths();
  ASSERT_FALSE(paths.empty());
  for (DType storage : kStorages) {
    SCOPED_TRACE(dtype_name(storage));
    auto scalar_ix = build_index(*scalar_model, storage);
    ASSERT_TRUE(scalar_ix.ok()) << scalar_ix.status().message();
    const Reference ref(*scalar_model, *scalar_ix, kClipEnd);
    std::uint64_t pruned_tested = 0, brute_tested = 0;
    for (KernelPath path : paths) {
      SCOPED_TRACE(kernel_path_name(path));
      auto m = test::load_spec(spec, LoadOptions{path, true});
      ASSERT_TRUE(m.ok()) << m.status().message();
      auto ix = build_index(*m, storage);
      ASSERT_TRUE(ix.ok()) << ix.status().message();
      for (std::size_t i = 0; i < queries.size(); ++i) {
        SCOPED_TRACE("query " + std::to_string(i) + " current " + std::to_string(currents[i]));
        const SearchResult bf = run_search(*ix, queries[i], SearchMethod::BruteForce, currents[i]);
        const SearchResult bb = run_search(*ix, queries[i], SearchMethod::BoundingBoxes, currents[i]);
        const SearchResult sc = run_search(*scalar_ix, queries[i], SearchMethod::BruteForce, currents[i]);
        EXPECT_EQ(bb.frame, bf.frame);
        EXPECT_EQ(bits(bb.cost), bits(bf.cost)) << bb.cost << " vs " << bf.cost;
        EXPECT_EQ(bf.frame, sc.frame);
        EXPECT_EQ(bits(bf.cost), bits(sc.cost)) << bf.cost << " vs " << sc.cost;
        EXPECT_EQ(bf.frames_tested, kFrames);
        EXPECT_LE(bb.frames_tested, kFrames);
        brute_tested += bf.frames_tested;
        pruned_tested += bb.frames_tested;
        if (path == paths.front()) {
          const auto [want_frame, want_cost] = ref.search(queries[i], currents[i], 20);
          const double tol = 1e-5 * want_cost + 1e-7;
          if (storage == DType::F32) {
            EXPECT_EQ(bf.frame, want_frame);
          } else if (bf.frame != want_frame) {  // quantised storages: only a near tie may differ
            EXPECT_NEAR(ref.cost(queries[i], static_cast<std::uint32_t>(bf.frame)), want_cost, tol);
          }
          EXPECT_NEAR(bf.cost, want_cost, tol);
        }
      }
    }
    // The boxes must prune something on this smooth data, or the bounding-box path is not tested.
    EXPECT_LT(pruned_tested * 2, brute_tested) << "bounding boxes computed " << pruned_tested << " of " << brute_tested;
  }
}

TEST(Search, DatabaseStoredAsInt8OrHalfIsReadDequantised) {
  tools::ModelSpec spec = search_spec(5);
  tools::ModelSpec q = spec;
  tools::TensorSpec& qx = *q.db_x;
  qx.dtype = tools::SpecDType::I8;
  qx.scales_per_row = false;
  qx.scales.assign(qx.cols, 0.05f);
  qx.offsets.assign(qx.cols, 0.0f);
  qx.i8.clear();
  for (float v : qx.f32)
    qx.i8.push_back(static_cast<std::int8_t>(std::max(-127.0f, std::min(127.0f, std::round(v / 0.05f)))));
  qx.f32.clear();
  auto m = test::load_spec(q);
  ASSERT_TRUE(m.ok()) << m.status().message();
  auto ix = SearchIndex::build(*m);
  ASSERT_TRUE(ix.ok()) << ix.status().message();
  const Reference ref(*m, *ix, kClipEnd);
  std::mt19937 rng(2);
  for (const auto& query : make_queries(*m, rng, 5, 10)) {
    const SearchResult bf = run_search(*ix, query, SearchMethod::BruteForce);
    const SearchResult bb = run_search(*ix, query, SearchMethod::BoundingBoxes);
    EXPECT_EQ(bf.frame, ref.search(query, -1, 0).first);
    EXPECT_EQ(bb.frame, bf.frame);
    EXPECT_EQ(bits(bb.cost), bits(bf.cost));
  }
}

// IEEE half bits of v, which must be 0 or a normal half with at most 11 significant bits.
std::uint16_t exact_half(float v) {
  if (v == 0.0f) return 0;
  int e = 0;
  const float m = std::frexp(std::fabs(v), &e);  // v = m 2^e, m in [0.5, 1)
  const auto mantissa = static_cast<std::uint32_t>(std::lround((m * 2.0f - 1.0f) * 1024.0f));
  const auto exponent = static_cast<std::uint32_t>(e - 1 + 15);
  return static_cast<std::uint16_t>((v < 0 ? 0x8000u : 0u) | (exponent << 10) | mantissa);
}

TEST(Search, DatabaseStoredAsHalfIsReadAsItsValues) {
  // Features rounded to 11 significant bits (exact in half), stored as float16 and as float32:
  // the same search, to the bit.
  tools::ModelSpec spec = search_spec(6);
  for (float& v : spec.db_x->f32) {
    int e = 0;
    std::frexp(v, &e);
    v = std::fabs(v) < 1e-4f ? 0.0f : std::ldexp(std::round(std::ldexp(v, 11 - e)), e - 11);
  }
  tools::ModelSpec h = spec;
  tools::TensorSpec& hx = *h.db_x;
  hx.dtype = tools::SpecDType::F16;
  hx.f16.clear();
  for (float v : hx.f32) hx.f16.push_back(exact_half(v));
  hx.f32.clear();
  auto m32 = test::load_spec(spec);
  auto m16 = test::load_spec(h);
  ASSERT_TRUE(m32.ok() && m16.ok()) << m16.status().message();
  auto ix32 = SearchIndex::build(*m32);
  auto ix16 = SearchIndex::build(*m16);
  ASSERT_TRUE(ix32.ok() && ix16.ok()) << ix16.status().message();
  std::mt19937 rng(3);
  for (const auto& query : make_queries(*m32, rng, 5, 10)) {
    for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
      const SearchResult a = run_search(*ix32, query, method);
      const SearchResult b = run_search(*ix16, query, method);
      EXPECT_EQ(a.frame, b.frame);
      EXPECT_EQ(bits(a.cost), bits(b.cost));
    }
  }
}

TEST(Search, ClipEndsAndFramesOutsideClipsAreNeverReturned) {
  auto m = test::load_spec(search_spec(9));
  ASSERT_TRUE(m.ok());
  for (DType storage : kStorages) {
    SCOPED_TRACE(dtype_name(storage));
    auto ix = build_index(*m, storage);
    auto all = build_index(*m, storage, 0);
    ASSERT_TRUE(ix.ok() && all.ok());
    // Each clip's last 20 frames, the gap between clips c and d, and all of the short clip d.
    for (std::uint32_t f : {699u, 690u, 680u, 1012u, 2999u, 2985u, 1460u, 1499u, 1500u, 1514u}) {
      const std::vector<float> q = row_of(*m, f);
      for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
        const SearchResult r = run_search(*ix, q, method);
        ASSERT_GE(r.frame, 0);
        bool ok = false;
        for (const tools::ClipSpec& c : kClips) ok = ok || (r.frame >= c.start && r.frame + kClipEnd < c.end);
        EXPECT_TRUE(ok) << "query row " << f << " returned frame " << r.frame;
        const bool in_clip = f < 1450 || f >= 1500;
        if (in_clip) {  // without the clip-end rule the row finds itself (or its twin row of equal cost)
          const SearchResult a = run_search(*all, q, method);
          if (storage == DType::F32) {
            EXPECT_EQ(a.frame, f);
            EXPECT_EQ(a.cost, 0.0f);
          }
        }
      }
    }
  }
}

TEST(Search, SurroundingFramesAreSkippedInTheSameClipOnly) {
  auto m = test::load_spec(search_spec(13));
  ASSERT_TRUE(m.ok());
  for (DType storage : kStorages) {
    SCOPED_TRACE(dtype_name(storage));
    auto ix = build_index(*m, storage);
    ASSERT_TRUE(ix.ok());
    for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
      // The query is frame 305's row; the character plays frame 300 of the same clip.
      // (Exact frames only for float32: a quantised row need not be nearest its own query.)
      const std::vector<float> q = row_of(*m, 305);
      if (storage == DType::F32) {
        EXPECT_EQ(run_search(*ix, q, method, 300, 0).frame, 305);
        EXPECT_EQ(run_search(*ix, q, method, 300, 4).frame, 305);  // |305 - 300| > 4
      }
      for (std::uint32_t window : {5u, 20u, 100u}) {  // |305 - 300| <= 5
        const SearchResult skipped = run_search(*ix, q, method, 300, window);
        // Another frame outside the window, or the current frame kept (nothing there is nearer).
        EXPECT_TRUE(skipped.frame == 300 || skipped.frame < 300 - std::int64_t(window) ||
                    skipped.frame > 300 + std::int64_t(window))
            << skipped.frame << " within " << window;
      }
      // Playing frame 702 of clip b (from 700), a window of 100 frames does not reach into clip
      // a: its frame 679 can be returned.
      const SearchResult other_clip = run_search(*ix, row_of(*m, 679), method, 702, 100);
      if (storage == DType::F32) {
        EXPECT_EQ(other_clip.frame, 679);
      }
      EXPECT_FALSE(other_clip.frame >= 700 && other_clip.frame <= 802) << other_clip.frame;
    }
  }
}

TEST(Search, CurrentFrameIsKeptWhenNothingIsStrictlyNearer) {
  auto m = test::load_spec(search_spec(17));
  ASSERT_TRUE(m.ok());
  for (DType storage : kStorages) {
    SCOPED_TRACE(dtype_name(storage));
    auto ix = build_index(*m, storage);
    ASSERT_TRUE(ix.ok());
    for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
      // Frame 2995 is in clip e's end (never returned) but may still be the frame playing.
      for (std::int64_t current : {1234, 2995, 0}) {
        const std::vector<float> q = row_of(*m, static_cast<std::uint32_t>(current));
        const SearchResult r = run_search(*ix, q, method, current, 20);
        if (storage == DType::F32) {
          EXPECT_EQ(r.frame, current);
        }  // cost 0: nothing is strictly nearer
        const SearchResult bf = run_search(*ix, q, SearchMethod::BruteForce, current, 20);
        EXPECT_EQ(r.frame, bf.frame);
        EXPECT_EQ(bits(r.cost), bits(bf.cost));
        if (storage == DType::F32) {
          EXPECT_EQ(r.cost, 0.0f);
        }
      }
    }
  }
}

TEST(Search, TiesGoToTheLowestFrameAndEqualCostKeepsTheCurrentFrame) {
  tools::ModelSpec spec = search_spec(19);
  const std::uint32_t dims = spec.x_size;
  std::vector<float>& x = spec.db_x->f32;
  for (std::uint32_t f : {2100u, 400u})
    std::copy_n(x.begin() + std::ptrdiff_t(1800) * dims, dims, x.begin() + std::size_t(f) * dims);
  auto m = test::load_spec(spec);
  ASSERT_TRUE(m.ok());
  for (DType storage : kStorages) {
    SCOPED_TRACE(dtype_name(storage));
    auto ix = build_index(*m, storage);
    ASSERT_TRUE(ix.ok());
    const std::vector<float> q = row_of(*m, 1800);
    for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
      EXPECT_EQ(run_search(*ix, q, method).frame, 400);
      EXPECT_EQ(run_search(*ix, q, method, 410, 20).frame, 1800);   // 400 is in the window
      EXPECT_EQ(run_search(*ix, q, method, 2100, 20).frame, 2100);  // 400 and 1800 only tie
    }
  }
}

TEST(Search, MisuseIsRefusedClearly) {
  auto m = test::load_spec(search_spec(23));
  ASSERT_TRUE(m.ok());
  auto ix = SearchIndex::build(*m);
  ASSERT_TRUE(ix.ok());
  std::vector<float> q = row_of(*m, 10);
  SearchResult r;
  r.frame = 77;
  SearchQuery query;
  std::vector<float> short_q(q.begin(), q.end() - 1);
  query.features = Span<const float>(short_q.data(), short_q.size());
  Status st = search(*ix, query, SearchMethod::BruteForce, r);
  EXPECT_EQ(st.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(st.message().find("26 features"), std::string::npos) << st.message();
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::vector<float> b = q;
    b[4] = bad;
    query.features = Span<const float>(b.data(), b.size());
    st = search(*ix, query, SearchMethod::BoundingBoxes, r);
    EXPECT_EQ(st.code(), ErrorCode::InvalidArgument);
    EXPECT_NE(st.message().find("feature 4"), std::string::npos) << st.message();
  }
  query.features = Span<const float>(q.data(), q.size());
  query.current_frame = kFrames;
  st = search(*ix, query, SearchMethod::BruteForce, r);
  EXPECT_EQ(st.code(), ErrorCode::OutOfRange);
  EXPECT_NE(st.message().find("3000"), std::string::npos) << st.message();
  query.current_frame = -2;
  EXPECT_EQ(search(*ix, query, SearchMethod::BruteForce, r).code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(r.frame, 77);  // nothing written on error

  // Building: no database, an unsupported storage, a feature without a matcher weight.
  auto no_db = test::load_spec(test::small_spec(1, 4, 3, {8}, 0));
  ASSERT_TRUE(no_db.ok());
  EXPECT_EQ(SearchIndex::build(*no_db).status().code(), ErrorCode::MissingData);
  SearchIndexOptions o;
  o.storage = DType::I4;
  auto i4 = SearchIndex::build(*m, o);
  EXPECT_EQ(i4.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(i4.status().message().find("int4"), std::string::npos) << i4.status().message();
  tools::ModelSpec renamed = search_spec(23, 64);
  renamed.x_segments[2].name = "left_foot_speed";
  auto r_model = test::load_spec(renamed);
  ASSERT_TRUE(r_model.ok()) << r_model.status().message();
  auto r_ix = SearchIndex::build(*r_model);
  EXPECT_EQ(r_ix.status().code(), ErrorCode::InvalidModel);
  EXPECT_NE(r_ix.status().message().find("left_foot_speed"), std::string::npos) << r_ix.status().message();
}

TEST(Search, SearchDoesNotAllocateAndRunsOnManyThreads) {
  auto m = test::load_spec(search_spec(29));
  ASSERT_TRUE(m.ok());
  std::mt19937 rng(3);
  const auto queries = make_queries(*m, rng, 4, 8);
  for (DType storage : kStorages) {
    auto ix = build_index(*m, storage);
    ASSERT_TRUE(ix.ok());
    SearchQuery query;
    query.current_frame = 500;
    SearchResult r;
    std::vector<SearchResult> want;
    const std::size_t before = lmm_test_allocations();
    for (const auto& q : queries) {
      query.features = Span<const float>(q.data(), q.size());
      for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
        if (!search(*ix, query, method, r).ok()) ADD_FAILURE();
      }
    }
    EXPECT_EQ(lmm_test_allocations(), before) << dtype_name(storage);
    want.reserve(queries.size());
    for (const auto& q : queries) want.push_back(run_search(*ix, q, SearchMethod::BoundingBoxes, 500));
    bool same[2] = {true, true};
    auto worker = [&](int t) {
      for (int rep = 0; rep < 20; ++rep)
        for (std::size_t i = 0; i < queries.size(); ++i) {
          SearchQuery wq;
          wq.features = Span<const float>(queries[i].data(), queries[i].size());
          wq.current_frame = 500;
          SearchResult wr;
          const bool ok = search(*ix, wq, SearchMethod::BoundingBoxes, wr).ok();
          same[t] = same[t] && ok && wr.frame == want[i].frame && bits(wr.cost) == bits(want[i].cost);
        }
    };
    std::thread a(worker, 0), b(worker, 1);
    a.join();
    b.join();
    EXPECT_TRUE(same[0] && same[1]);
  }
}
