// The matching search's benchmark: time per query against database size. For each raw (or
// model) .lmm given: brute force on every kernel path this CPU runs (float32 storage), bounding
// boxes with float32, float16 and int8 storage (the default path), and nanoflann's KD-tree on the
// same normalised float32 features of the searchable frames (when the build found nanoflann).
// Every method answers the same queries: database rows plus Gaussian noise (fixed seed), with
// current_frame -1 (nanoflann knows no current frame); nanoflann's and bounding boxes' frames are
// checked against brute force's.
//
//   lmm_bench_search --raw a.lmm [--raw b.lmm ...] [--queries N] [--json out.json] [--md out.md]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lmm/lmm.h"
#include "search_peer.h"

namespace lmm::bench {
namespace {

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "lmm_bench_search: %s\n", message.c_str());
  std::exit(1);
}

struct Options {
  std::vector<std::string> raws;
  std::size_t queries = 1000;
  std::string json, md;
  double noise = 0.1;  // the queries' noise, in standard deviations of each feature
  std::uint32_t ignore_clip_end = 20;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) die(a + " needs a value");
      return argv[++i];
    };
    if (a == "--raw") {
      o.raws.push_back(value());
    } else if (a == "--queries") {
      o.queries = std::stoul(value());
    } else if (a == "--json") {
      o.json = value();
    } else if (a == "--md") {
      o.md = value();
    } else if (a == "--noise") {
      o.noise = std::stod(value());
    } else if (a == "-h" || a == "--help") {
      std::printf(
          "usage: lmm_bench_search --raw a.lmm [--raw b.lmm ...] [--queries N] [--noise SIGMAS] "
          "[--json out.json] [--md out.md]\n");
      std::exit(0);
    } else {
      die("unknown argument '" + a + "'");
    }
  }
  if (o.raws.empty()) die("no --raw file given");
  if (o.queries == 0) die("--queries must be positive");
  return o;
}

struct Row {
  std::string file, method, path, storage;
  std::uint32_t frames = 0, dims = 0;
  double p50_us = 0, mean_us = 0, tested = 0;
  std::size_t bytes = 0;
  std::size_t mismatches = 0;  // queries whose frame differs from brute force's
  double build_ms = 0;
};

double elapsed_us(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// Times `one(i)` on every query (one warm-up pass first); fills p50 and mean.
void time_queries(std::size_t n, const std::function<void(std::size_t)>& one, Row& row) {
  std::vector<double> t(n);
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 64); ++i) one(i);
  for (std::size_t i = 0; i < n; ++i) {
    const auto a = std::chrono::steady_clock::now();
    one(i);
    t[i] = elapsed_us(a, std::chrono::steady_clock::now());
  }
  double sum = 0;
  for (double v : t) sum += v;
  row.mean_us = sum / double(n);
  std::nth_element(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(n / 2), t.end());
  row.p50_us = t[n / 2];
}

template <class T>
T check(Result<T> r, const std::string& what) {
  if (!r) die(what + ": " + r.status().to_string());
  return std::move(r).value();
}

void bench_file(const std::string& file, const Options& o, std::vector<Row>& rows) {
  Model base = check(Model::load_file(file), file);
  const std::uint32_t frames = base.database().frames, dims = base.feature_size();
  std::fprintf(stderr, "%s: %u frames, %u features\n", file.c_str(), frames, dims);

  // Queries: rows of random frames plus noise of o.noise standard deviations per feature.
  std::vector<float> x(dims);
  std::vector<double> sum(dims, 0.0), sq(dims, 0.0);
  for (std::uint32_t f = 0; f < frames; ++f) {
    if (!database_features(base, f, x)) die(file + ": cannot read database x");
    for (std::uint32_t d = 0; d < dims; ++d) sum[d] += x[d], sq[d] += double(x[d]) * x[d];
  }
  std::vector<float> sd(dims);
  for (std::uint32_t d = 0; d < dims; ++d)
    sd[d] = static_cast<float>(std::sqrt(std::max(0.0, sq[d] / frames - (sum[d] / frames) * (sum[d] / frames))));
  std::mt19937 rng(42);
  std::uniform_int_distribution<std::uint32_t> pick(0, frames - 1);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  std::vector<float> queries(o.queries * dims);
  for (std::size_t q = 0; q < o.queries; ++q) {
    (void)database_features(base, pick(rng), x);
    for (std::uint32_t d = 0; d < dims; ++d)
      queries[q * dims + d] = x[d] + static_cast<float>(o.noise) * sd[d] * noise(rng);
  }
  auto query_of = [&](std::size_t q) {
    SearchQuery s;
    s.features = Span<const float>(queries.data() + q * dims, dims);
    s.current_frame = -1;
    return s;
  };

  std::vector<std::int64_t> truth(o.queries, -1);  // brute force's frames (default path, float32)
  auto add = [&](Row r) {
    r.file = file;
    r.frames = frames;
    r.dims = dims;
    std::fprintf(stderr, "  %-14s %-10s %-8s p50 %9.2f us  mean %9.2f us  tested %10.0f  mismatches %zu\n",
                 r.method.c_str(), r.path.c_str(), r.storage.c_str(), r.p50_us, r.mean_us, r.tested, r.mismatches);
    rows.push_back(r);
  };

  const KernelPath best = default_kernel_path();
  std::vector<KernelPath> paths = available_kernel_paths();
  // The default path first: its brute force is every other method's reference.
  std::stable_partition(paths.begin(), paths.end(), [&](KernelPath p) { return p == best; });
  for (KernelPath path : paths) {
    LoadOptions lo;
    lo.kernel_path = path;
    Model m = check(Model::load_file(file, lo), file);
    const bool is_best = path == best;
    for (DType storage : {DType::F32, DType::F16, DType::I8}) {
      // Every path's brute force on float32; the quantised storages and the boxes on the best path.
      if (!is_best && storage != DType::F32) continue;
      SearchIndexOptions io;
      io.storage = storage;
      io.ignore_clip_end = o.ignore_clip_end;
      const auto b0 = std::chrono::steady_clock::now();
      SearchIndex ix = check(SearchIndex::build(m, io), file + " index");
      const double build_ms = elapsed_us(b0, std::chrono::steady_clock::now()) / 1000.0;
      for (SearchMethod method : {SearchMethod::BruteForce, SearchMethod::BoundingBoxes}) {
        if (method == SearchMethod::BoundingBoxes && !is_best) continue;
        if (method == SearchMethod::BruteForce && storage != DType::F32 && !is_best) continue;
        Row r;
        r.method = method == SearchMethod::BruteForce ? "brute_force" : "bounding_boxes";
        r.path = kernel_path_name(path);
        r.storage = dtype_name(storage);
        r.bytes = ix.bytes();
        r.build_ms = build_ms;
        std::vector<SearchResult> results(o.queries);
        time_queries(
            o.queries,
            [&](std::size_t q) {
              if (!search(ix, query_of(q), method, results[q])) die("search failed");
            },
            r);
        double tested = 0;
        for (std::size_t q = 0; q < o.queries; ++q) {
          tested += double(results[q].frames_tested);
          if (is_best && storage == DType::F32 && method == SearchMethod::BruteForce) truth[q] = results[q].frame;
          // Quantised storages search other values: their frames are not expected to be equal.
          if (storage == DType::F32 && results[q].frame != truth[q]) ++r.mismatches;
        }
        r.tested = tested / double(o.queries);
        add(r);
      }
      if (storage != DType::F32 || !is_best) continue;

      // nanoflann over the same normalised float32 features of the searchable frames.
      std::vector<float> points;
      std::vector<std::uint32_t> frame_of;
      const Span<const float> mean = ix.mean(), inv = ix.inverse_scale();
      std::vector<bool> valid(frames, false);
      const auto& clips = m.database().clips;
      if (clips.empty()) {
        for (std::uint32_t f = 0; f + o.ignore_clip_end < frames; ++f) valid[f] = true;
      }
      for (const Clip& c : clips)
        for (std::uint32_t f = c.start; f + o.ignore_clip_end < c.end; ++f) valid[f] = true;
      for (std::uint32_t f = 0; f < frames; ++f) {
        if (!valid[f]) continue;
        (void)database_features(m, f, x);
        for (std::uint32_t d = 0; d < dims; ++d) points.push_back((x[d] - mean[d]) * inv[d]);
        frame_of.push_back(f);
      }
      std::vector<float> normalised(o.queries * dims);
      for (std::size_t q = 0; q < o.queries; ++q)
        for (std::uint32_t d = 0; d < dims; ++d) normalised[q * dims + d] = (queries[q * dims + d] - mean[d]) * inv[d];
      for (std::size_t leaf : {8, 16, 32, 64}) {
        const auto t0 = std::chrono::steady_clock::now();
        auto tree = make_nanoflann(points.data(), frame_of.size(), dims, leaf);
        if (!tree) {
          std::fprintf(stderr, "  (nanoflann not built in: no KD-tree peer)\n");
          break;
        }
        Row r;
        r.method = "nanoflann_kd";
        r.path = "leaf " + std::to_string(leaf);
        r.storage = "float32";
        r.build_ms = elapsed_us(t0, std::chrono::steady_clock::now()) / 1000.0;
        r.bytes = points.size() * sizeof(float);  // the points it reads (its tree nodes come on top)
        std::vector<std::uint32_t> found(o.queries);
        time_queries(
            o.queries,
            [&](std::size_t q) {
              float dist;
              found[q] = tree->nearest(normalised.data() + q * dims, &dist);
            },
            r);
        for (std::size_t q = 0; q < o.queries; ++q)
          if (std::int64_t(frame_of[found[q]]) != truth[q]) ++r.mismatches;
        r.tested = 0;  // nanoflann does not say
        add(r);
      }
    }
  }
}

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

void write_json(const std::string& path, const Options& o, const std::vector<Row>& rows) {
  std::ofstream f(path);
  if (!f) die("cannot write " + path);
  f << "{\n  \"queries\": " << o.queries << ",\n  \"noise_sigmas\": " << o.noise
    << ",\n  \"ignore_clip_end\": " << o.ignore_clip_end << ",\n  \"rows\": [\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    f << "    {\"file\": \"" << json_escape(r.file) << "\", \"frames\": " << r.frames << ", \"dims\": " << r.dims
      << ", \"method\": \"" << r.method << "\", \"path\": \"" << r.path << "\", \"storage\": \"" << r.storage
      << "\", \"p50_us\": " << r.p50_us << ", \"mean_us\": " << r.mean_us << ", \"frames_tested\": " << r.tested
      << ", \"index_bytes\": " << r.bytes << ", \"build_ms\": " << r.build_ms
      << ", \"mismatches_vs_brute_force\": " << r.mismatches << "}" << (i + 1 < rows.size() ? "," : "") << "\n";
  }
  f << "  ]\n}\n";
}

void write_md(const std::string& path, const Options& o, const std::vector<Row>& rows) {
  std::ofstream f(path);
  if (!f) die("cannot write " + path);
  f << "# Matching search: time per query\n\n"
    << o.queries << " queries per method (database rows + " << o.noise
    << " standard deviations of Gaussian noise per feature, seed 42, current_frame -1), ignore_clip_end "
    << o.ignore_clip_end << ". Written by bench/search_bench.cpp (lmm_bench_search).\n"
    << "Mismatches: queries whose frame differs from brute force's (default path, float32); quantised "
       "storages search other values and are not compared.\n\n"
    << "| file | frames | method | path | storage | p50 us | mean us | frames tested | index MB | build ms | "
       "mismatches |\n"
    << "|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|\n";
  char buf[512];
  for (const Row& r : rows) {
    const std::string name = r.file.substr(r.file.find_last_of('/') + 1);
    const bool quantised = r.storage != "float32";
    std::snprintf(buf, sizeof buf, "| %s | %u | %s | %s | %s | %.1f | %.1f | %s | %.2f | %.0f | %s |\n", name.c_str(),
                  r.frames, r.method.c_str(), r.path.c_str(), r.storage.c_str(), r.p50_us, r.mean_us,
                  r.method == "nanoflann_kd" ? "-" : std::to_string(std::llround(r.tested)).c_str(),
                  double(r.bytes) / 1e6, r.build_ms, quantised ? "-" : std::to_string(r.mismatches).c_str());
    f << buf;
  }
}

}  // namespace
}  // namespace lmm::bench

int main(int argc, char** argv) {
  using namespace lmm::bench;
  const Options o = parse(argc, argv);
  std::vector<Row> rows;
  for (const std::string& file : o.raws) bench_file(file, o, rows);
  if (!o.json.empty()) write_json(o.json, o, rows);
  if (!o.md.empty()) write_md(o.md, o, rows);
  return 0;
}
