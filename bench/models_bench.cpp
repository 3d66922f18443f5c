// Many models side by side in one run (Google Benchmark): each model's decompression of one pose
// and of a batch of 256 on the best kernel path this CPU runs, and the raw database lookup, so
// that the study's rows (train/lmm_train/study.py) are timed under the same conditions.
//
//   lmm_bench_models [--raw raw.lmm] LABEL=model.lmm ... [benchmark flags]
//
// A model with a database decodes its own frames (random order, fetched and dequantised as the
// runtime does); one without (an imported reference network) decodes unit-normal inputs.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bench_config.h"
#include "format/inspect.h"
#include "lmm/lmm.h"

namespace lmm::bench {
namespace {

constexpr std::size_t kBatch = 256;
constexpr std::size_t kInputRows = 4096;  // rows of given inputs for a model without a database
constexpr unsigned kSeed = 42;

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "lmm_bench_models: %s\n", message.c_str());
  std::exit(1);
}

struct Entry {
  std::string label;
  std::unique_ptr<Model> model;
  std::vector<std::uint32_t> frames;  // random database frames, or empty
  std::vector<float> x, z;            // given inputs (kInputRows rows) when there is no database
};

std::unique_ptr<Model> load(const std::string& path) {
  auto m = Model::load_file(path);
  if (!m) die(path + ": " + m.status().message());
  if (m->network(NetworkRole::Decompressor) == nullptr) die(path + ": has no decompressor");
  return std::make_unique<Model>(std::move(*m));
}

void prepare(Entry& e) {
  const Model& m = *e.model;
  std::mt19937 rng(kSeed);
  if (m.database().frames > 0) {
    e.frames.resize(m.database().frames);
    std::iota(e.frames.begin(), e.frames.end(), 0u);
    std::shuffle(e.frames.begin(), e.frames.end(), rng);
    return;
  }
  // Inputs distributed as the network's normalisation says its inputs are.
  detail::FloatNetworkView net;
  const Status s = detail::float_network_view(m, NetworkRole::Decompressor, &net);
  if (!s) die(e.label + ": no database and not a float32 network (" + s.message() + ")");
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  std::normal_distribution<float> unit(0.0f, 1.0f);
  e.x.resize(kInputRows * xs);
  e.z.resize(kInputRows * zs);
  for (std::size_t r = 0; r < kInputRows; ++r) {
    for (std::size_t c = 0; c < xs + zs; ++c) {
      const float v = net.input_mean[c] + unit(rng) * net.input_std[c];
      (c < xs ? e.x[r * xs + c] : e.z[r * zs + c - xs]) = v;
    }
  }
}

void fail(benchmark::State& state, const Status& s) { state.SkipWithError(s.message().c_str()); }

void single(benchmark::State& state, const Entry* e) {
  const Model& m = *e->model;
  Workspace ws(m);
  std::vector<float> y(m.pose_size());
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  std::size_t k = 0;
  for (auto _ : state) {
    Status s;
    if (!e->frames.empty()) {
      s = decompress_frame(m, e->frames[k++ % e->frames.size()], ws, y);
    } else {
      const std::size_t r = k++ % kInputRows;
      s = decompress(m, Span<const float>(e->x.data() + r * xs, xs), Span<const float>(e->z.data() + r * zs, zs), ws,
                     y);
    }
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

void batch(benchmark::State& state, const Entry* e) {
  const Model& m = *e->model;
  Workspace ws(m, kBatch);
  std::vector<float> y(kBatch * m.pose_size());
  std::vector<std::uint32_t> frames(kBatch);
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  std::size_t k = 0;
  for (auto _ : state) {
    Status s;
    if (!e->frames.empty()) {
      for (std::uint32_t& f : frames) f = e->frames[k++ % e->frames.size()];
      s = decompress_frames(m, frames, ws, y);
    } else {
      const std::size_t r = (k++ * kBatch) % (kInputRows - kBatch + 1);
      s = decompress_batch(m, kBatch, Span<const float>(e->x.data() + r * xs, kBatch * xs),
                           Span<const float>(e->z.data() + r * zs, kBatch * zs), ws, y);
    }
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kBatch));
  state.counters["batch"] = double(kBatch);
}

// A database frame's latent alone (stored per frame, or interpolated between keys): the part of
// `single` that is not the network.
void latent(benchmark::State& state, const Entry* e) {
  const Model& m = *e->model;
  std::vector<float> z(m.latent_size());
  std::size_t k = 0;
  for (auto _ : state) {
    const Status s = database_latent(m, e->frames[k++ % e->frames.size()], z);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

void raw_lookup(benchmark::State& state, const Model* raw, const std::vector<std::uint32_t>* frames) {
  std::vector<float> y(raw->pose_size());
  Pose pose(raw->skeleton());
  std::size_t k = 0;
  for (auto _ : state) {
    Status s = lookup_raw_frame(*raw, (*frames)[k++ % frames->size()], y);
    if (s) s = decode_local_pose(*raw, y, pose);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(pose.local_rotations.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

constexpr const char* kUsage =
    "usage: lmm_bench_models [--raw raw.lmm] LABEL=model.lmm ... [benchmark flags]\n"
    "  Times LABEL/single and LABEL/batch/256 (decompression, best kernel path) for every model,\n"
    "  LABEL/latent (a database frame's latent alone: stored, or interpolated between keys) for models\n"
    "  with a database, and raw_lookup/random (lookup + decode of a raw frame) with --raw, in one run.\n";

}  // namespace
}  // namespace lmm::bench

int main(int argc, char** argv) {
  using namespace lmm;
  using namespace lmm::bench;
  std::vector<char*> args = {argv[0]};
  std::vector<std::unique_ptr<Entry>> entries;
  std::string raw_path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const std::size_t eq = a.find('=');
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--raw" && i + 1 < argc) {
      raw_path = argv[++i];
    } else if (a.rfind("--", 0) != 0 && eq != std::string::npos && eq > 0) {
      auto e = std::make_unique<Entry>();
      e->label = a.substr(0, eq);
      e->model = load(a.substr(eq + 1));
      prepare(*e);
      entries.push_back(std::move(e));
    } else if (a.rfind("--", 0) == 0) {
      args.push_back(argv[i]);
    } else {
      std::fprintf(stderr, "lmm_bench_models: '%s': expected LABEL=model.lmm\n%s", argv[i], kUsage);
      return 2;
    }
  }
  if (entries.empty() && raw_path.empty()) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  std::unique_ptr<Model> raw;
  std::vector<std::uint32_t> raw_frames;
  if (!raw_path.empty()) {
    auto m = Model::load_file(raw_path);
    if (!m) die(raw_path + ": " + m.status().message());
    raw = std::make_unique<Model>(std::move(*m));
    if (raw->database().frames == 0) die(raw_path + ": has no frames");
    raw_frames.resize(raw->database().frames);
    std::iota(raw_frames.begin(), raw_frames.end(), 0u);
    std::shuffle(raw_frames.begin(), raw_frames.end(), std::mt19937(kSeed));
    benchmark::RegisterBenchmark("raw_lookup/random", raw_lookup, raw.get(), &raw_frames);
  }
  for (const auto& e : entries) {
    benchmark::RegisterBenchmark((e->label + "/single").c_str(), single, e.get());
    benchmark::RegisterBenchmark((e->label + "/batch/" + std::to_string(kBatch)).c_str(), batch, e.get());
    if (!e->frames.empty()) benchmark::RegisterBenchmark((e->label + "/latent").c_str(), latent, e.get());
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  benchmark::AddCustomContext("kernel_path", kernel_path_name(default_kernel_path()));
  benchmark::AddCustomContext("lmm_flags", LMM_BENCH_FLAGS);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
