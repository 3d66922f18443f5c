// lmm's benchmark suite (Google Benchmark). Every case runs on the same model and data in one
// process: the raw pose database lookup, lmm's decompression on every kernel path this CPU
// runs (single pose and batches), the peers on the same network, and the machine's limits.
//
//   lmm_bench --model model.lmm --raw raw.lmm [--holden holden.lmm] [benchmark flags]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bench_config.h"
#include "format/model_impl.h"
#include "limits.h"
#include "lmm/lmm.h"
#include "peers.h"

namespace lmm::bench {
namespace {

struct Options {
  std::string model, raw, holden, int8;
};

constexpr std::size_t kBatches[] = {1, 8, 64, 256, 1024};

PlainNetwork plain_network(const Model& m, NetworkRole role) {
  const fb::Network* net = m.impl().network_by_role[static_cast<int>(role)];
  PlainNetwork p;
  for (const fb::Dense* d : *net->layers()) {
    p.weights.emplace_back(d->weight()->f32()->begin(), d->weight()->f32()->end());
    p.biases.emplace_back(d->bias()->begin(), d->bias()->end());
    p.inputs.push_back(d->inputs());
    p.outputs.push_back(d->outputs());
  }
  p.in_mean.assign(net->input_mean()->begin(), net->input_mean()->end());
  p.in_std.assign(net->input_std()->begin(), net->input_std()->end());
  p.out_mean.assign(net->output_mean()->begin(), net->output_mean()->end());
  p.out_std.assign(net->output_std()->begin(), net->output_std()->end());
  return p;
}

// Multiply-adds per pose actually done by a kernel that skips the zero inputs of layers after
// a ReLU, measured on the given inputs (rows x inputs).
double sparse_macs(const PlainNetwork& p, const std::vector<float>& inputs, std::size_t rows,
                   double* nonzero_fraction) {
  double macs = 0.0, nz_sum = 0.0, nz_count = 0.0;
  std::vector<double> v, next;
  for (std::size_t r = 0; r < rows; ++r) {
    v.assign(p.inputs[0], 0.0);
    for (std::size_t i = 0; i < p.inputs[0]; ++i)
      v[i] = (double(inputs[r * p.inputs[0] + i]) - p.in_mean[i]) / p.in_std[i];
    for (std::size_t l = 0; l < p.weights.size(); ++l) {
      std::size_t active = p.inputs[l];
      if (l > 0) {
        active = static_cast<std::size_t>(std::count_if(v.begin(), v.end(), [](double x) { return x != 0.0; }));
        nz_sum += double(active) / double(p.inputs[l]);
        nz_count += 1.0;
      }
      macs += double(active) * double(p.outputs[l]);
      next.assign(p.outputs[l], 0.0);
      for (std::size_t o = 0; o < p.outputs[l]; ++o) {
        double acc = p.biases[l][o];
        for (std::size_t i = 0; i < p.inputs[l]; ++i) acc += double(p.weights[l][o * p.inputs[l] + i]) * v[i];
        next[o] = (l + 1 < p.weights.size()) ? std::max(acc, 0.0) : acc;
      }
      v.swap(next);
    }
  }
  *nonzero_fraction = nz_count > 0 ? nz_sum / nz_count : 1.0;
  return macs / double(rows);
}

double dense_macs(const PlainNetwork& p) {
  double macs = 0.0;
  for (std::size_t l = 0; l < p.weights.size(); ++l) macs += double(p.inputs[l]) * double(p.outputs[l]);
  return macs;
}

#if defined(__x86_64__)
bool cpu_has(KernelPath p) { return kernel_path_available(p); }
#endif

void fail(benchmark::State& state, const Status& s) { state.SkipWithError(s.message().c_str()); }

struct Suite {
  Options options;
  std::map<std::string, std::unique_ptr<Model>> models;  // key: path name (+ "/dense")
  std::unique_ptr<Model> raw;
  std::unique_ptr<Model> holden;
  std::vector<std::uint32_t> random_frames, sequential_frames;
  std::vector<float> x_rows, z_rows, holden_inputs;  // database rows of random frames, for the peers
  std::size_t rows = 0;
  PlainNetwork net, holden_net;
  std::unique_ptr<HoldenLoop> holden_loop, holden_loop_ref;
  std::unique_ptr<EigenPeer> eigen, eigen_ref;
  std::vector<float> peer_inputs;  // rows x (x + z), the decompressor's input
  std::vector<float> bandwidth_buffer;
};

Suite* g = nullptr;

std::unique_ptr<Model> load(const std::string& path, KernelPath kp, bool skip) {
  LoadOptions o;
  o.kernel_path = kp;
  o.skip_zero_inputs = skip;
  auto m = Model::load_file(path, o);
  if (!m) {
    std::fprintf(stderr, "lmm_bench: %s\n", m.status().message().c_str());
    std::exit(1);
  }
  return std::make_unique<Model>(std::move(*m));
}

// ---- cases -------------------------------------------------------------------------------

void raw_lookup(benchmark::State& state, bool random) {
  const Model& raw = *g->raw;
  std::vector<float> y(raw.pose_size());
  Pose pose(raw.skeleton());
  const std::vector<std::uint32_t>& frames = random ? g->random_frames : g->sequential_frames;
  std::size_t k = 0;
  for (auto _ : state) {
    const std::uint32_t f = frames[k++ % frames.size()];
    Status s = lookup_raw_frame(raw, f, y);
    if (s) s = decode_local_pose(raw, y, pose);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(pose.local_rotations.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

void raw_copy(benchmark::State& state) {
  const Model& raw = *g->raw;
  const detail::TensorView& t = raw.impl().db_y;
  const float* base = static_cast<const float*>(t.data);
  std::vector<float> y(raw.pose_size());
  std::size_t k = 0;
  for (auto _ : state) {
    const std::uint32_t f = g->random_frames[k++ % g->random_frames.size()];
    std::memcpy(y.data(), base + std::size_t(f) * t.cols, t.cols * sizeof(float));
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

void lmm_single(benchmark::State& state, const Model* m, bool decode, double macs) {
  Workspace ws(*m);
  std::vector<float> y(m->pose_size());
  Pose pose(m->skeleton());
  std::size_t k = 0;
  for (auto _ : state) {
    const std::uint32_t f = g->random_frames[k++ % g->random_frames.size()];
    Status s = decompress_frame(*m, f, ws, y);
    if (s && decode) s = decode_local_pose(*m, y, pose);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
  state.counters["macs_per_pose"] = macs;
}

void lmm_batch(benchmark::State& state, const Model* m, std::size_t n, double macs) {
  Workspace ws(*m, n);
  std::vector<float> y(n * m->pose_size());
  std::vector<std::uint32_t> frames(n);
  std::size_t k = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) frames[i] = g->random_frames[k++ % g->random_frames.size()];
    Status s = decompress_frames(*m, frames, ws, y);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["batch"] = double(n);
  state.counters["macs_per_pose"] = macs;
}

void lmm_given(benchmark::State& state, const Model* m, const std::vector<float>* inputs, double macs) {
  Workspace ws(*m);
  std::vector<float> y(m->pose_size());
  const std::size_t xs = m->feature_size(), zs = m->latent_size(), n = inputs->size() / (xs + zs);
  std::size_t k = 0;
  for (auto _ : state) {
    const float* row = inputs->data() + (k++ % n) * (xs + zs);
    Status s = decompress(*m, Span<const float>(row, xs), Span<const float>(row + xs, zs), ws, y);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
  state.counters["macs_per_pose"] = macs;
}

void peer_loop(benchmark::State& state, HoldenLoop* peer, const std::vector<float>* inputs, std::size_t in,
               std::size_t out, double macs) {
  std::vector<float> y(out);
  const std::size_t n = inputs->size() / in;
  std::size_t k = 0;
  for (auto _ : state) {
    peer->evaluate(inputs->data() + (k++ % n) * in, y.data());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
  state.counters["macs_per_pose"] = macs;
}

void peer_eigen(benchmark::State& state, EigenPeer* peer, const std::vector<float>* inputs, std::size_t in,
                std::size_t out, std::size_t batch, double macs) {
  std::vector<float> y(out * batch);
  const std::size_t n = inputs->size() / in;
  std::size_t k = 0;
  for (auto _ : state) {
    if (batch == 1) {
      peer->evaluate(inputs->data() + (k++ % n) * in, y.data());
    } else {
      const std::size_t start = (k * batch) % (n - batch + 1);
      ++k;
      peer->evaluate_batch(inputs->data() + start * in, y.data(), batch);
    }
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(batch));
  state.counters["batch"] = double(batch);
  state.counters["macs_per_pose"] = macs;
}

template <class Fn>
void limit_case(benchmark::State& state, Fn fn, std::int64_t macs_per_round, const char* unit) {
  const std::int64_t rounds = 1 << 16;
  for (auto _ : state) benchmark::DoNotOptimize(fn(rounds));
  state.counters[unit] = benchmark::Counter(double(state.iterations()) * double(rounds) * double(macs_per_round),
                                            benchmark::Counter::kIsRate);
}

#if defined(__x86_64__)
void bandwidth_case(benchmark::State& state, std::size_t bytes) {
  const std::size_t floats = bytes / sizeof(float);
  const std::int64_t passes = std::max<std::int64_t>(1, std::int64_t((64u << 20) / bytes));
  const float* data = g->bandwidth_buffer.data();
  read_bandwidth(data, floats, 1);  // warm the caches
  for (auto _ : state) benchmark::DoNotOptimize(read_bandwidth(data, floats, passes));
  state.counters["bytes_per_second"] =
      benchmark::Counter(double(state.iterations()) * double(passes) * double(floats / 128 * 128 * sizeof(float)),
                         benchmark::Counter::kIsRate);
  state.counters["buffer_bytes"] = double(bytes);
}
#endif

void register_all(bool quick) {
  Suite& s = *g;
  std::vector<KernelPath> paths;
  for (KernelPath p : available_kernel_paths())
    if (p != KernelPath::AVXVNNI && p != KernelPath::AVX512VNNI && p != KernelPath::NEONDOT) paths.push_back(p);
  double nz = 1.0;
  const double macs_sparse = sparse_macs(s.net, s.peer_inputs, std::min<std::size_t>(s.rows, 512), &nz);
  const double macs_dense = dense_macs(s.net);
  std::printf(
      "decompressor: %.0f multiply-adds dense, %.0f when skipping zero inputs (%.1f%% of hidden inputs non-zero)\n",
      macs_dense, macs_sparse, 100.0 * nz);

  benchmark::RegisterBenchmark("raw_lookup/sequential", raw_lookup, false);
  benchmark::RegisterBenchmark("raw_lookup/random", raw_lookup, true);
  benchmark::RegisterBenchmark("raw_copy_y/random", raw_copy);
  for (KernelPath p : paths) {
    const std::string name = kernel_path_name(p);
    const Model* sparse = s.models.at(name).get();
    const Model* dense = s.models.at(name + "/dense").get();
    benchmark::RegisterBenchmark(("lmm/" + name + "/single").c_str(), lmm_single, sparse, false, macs_sparse);
    benchmark::RegisterBenchmark(("lmm/" + name + "/single_dense").c_str(), lmm_single, dense, false, macs_dense);
    benchmark::RegisterBenchmark(("lmm/" + name + "/single+decode").c_str(), lmm_single, sparse, true, macs_sparse);
    for (std::size_t n : kBatches) {
      if (quick && p == KernelPath::Scalar && n > 64) continue;
      // One row goes through the single-pose kernel, which skips zero inputs.
      benchmark::RegisterBenchmark(("lmm/" + name + "/batch/" + std::to_string(n)).c_str(), lmm_batch, sparse, n,
                                   n == 1 ? macs_sparse : macs_dense);
    }
  }
  const std::size_t in = s.net.inputs.front(), out = s.net.outputs.back();
  benchmark::RegisterBenchmark("peer/holden_loop/single", peer_loop, s.holden_loop.get(), &s.peer_inputs, in, out,
                               macs_sparse);
  if (EigenPeer::available()) {
    benchmark::RegisterBenchmark("peer/eigen/single", peer_eigen, s.eigen.get(), &s.peer_inputs, in, out,
                                 std::size_t(1), macs_dense);
    for (std::size_t n : kBatches)
      if (n > 1)
        benchmark::RegisterBenchmark(("peer/eigen/batch/" + std::to_string(n)).c_str(), peer_eigen, s.eigen.get(),
                                     &s.peer_inputs, in, out, n, macs_dense);
  }
  if (!s.options.int8.empty()) {
    // int8 kernels differ on every path (VNNI, AVX-VNNI, maddubs, ...): all of them.
    const double groups_dense = macs_dense;
    for (KernelPath p : available_kernel_paths()) {
      const std::string name = kernel_path_name(p);
      const Model* sparse = s.models.at("int8/" + name).get();
      benchmark::RegisterBenchmark(("lmm_int8/" + name + "/single").c_str(), lmm_single, sparse, false, groups_dense);
      for (std::size_t n : kBatches) {
        if (quick && p == KernelPath::Scalar && n > 64) continue;
        benchmark::RegisterBenchmark(("lmm_int8/" + name + "/batch/" + std::to_string(n)).c_str(), lmm_batch, sparse, n,
                                     groups_dense);
      }
    }
  }
  if (s.holden) {
    double hnz = 1.0;
    const double h_sparse = sparse_macs(s.holden_net, s.holden_inputs, 512, &hnz);
    const double h_dense = dense_macs(s.holden_net);
    std::printf("reference network: %.0f multiply-adds dense, %.0f skipping zeros (%.1f%% non-zero)\n", h_dense,
                h_sparse, 100 * hnz);
    for (KernelPath p : paths) {
      const std::string name = kernel_path_name(p);
      const Model* m = s.models.at("holden/" + name).get();
      benchmark::RegisterBenchmark(("holden_net/lmm/" + name + "/single").c_str(), lmm_given, m, &s.holden_inputs,
                                   h_sparse);
    }
    const std::size_t hin = s.holden_net.inputs.front(), hout = s.holden_net.outputs.back();
    benchmark::RegisterBenchmark("holden_net/peer/holden_loop/single", peer_loop, s.holden_loop_ref.get(),
                                 &s.holden_inputs, hin, hout, h_sparse);
    if (EigenPeer::available())
      benchmark::RegisterBenchmark("holden_net/peer/eigen/single", peer_eigen, s.eigen_ref.get(), &s.holden_inputs, hin,
                                   hout, std::size_t(1), h_dense);
  }
#if defined(__x86_64__)
  if (cpu_has(KernelPath::AVX512))
    benchmark::RegisterBenchmark("limit/fma/avx512", limit_case<float (*)(std::int64_t)>, &fma_peak_avx512,
                                 kLimitMacsAvx512, "macs_per_second");
  if (cpu_has(KernelPath::AVX2))
    benchmark::RegisterBenchmark("limit/fma/avx2", limit_case<float (*)(std::int64_t)>, &fma_peak_avx2, kLimitMacsAvx2,
                                 "macs_per_second");
  benchmark::RegisterBenchmark("limit/fma/sse", limit_case<float (*)(std::int64_t)>, &fma_peak_sse, kLimitMacsSse,
                               "macs_per_second");
  if (cpu_has(KernelPath::AVX512VNNI)) {
    benchmark::RegisterBenchmark("limit/int8/vnni512", limit_case<std::int32_t (*)(std::int64_t)>, &dot_peak_vnni512,
                                 kLimitMacsVnni512, "macs_per_second");
    benchmark::RegisterBenchmark("limit/int8/vnni256", limit_case<std::int32_t (*)(std::int64_t)>, &dot_peak_vnni256,
                                 kLimitMacsVnni256, "macs_per_second");
  }
  if (cpu_has(KernelPath::AVX512))
    benchmark::RegisterBenchmark("limit/int8/avx512bw_maddubs", limit_case<std::int32_t (*)(std::int64_t)>,
                                 &dot_peak_avx512bw_maddubs, kLimitMacsMaddubs512, "macs_per_second");
  if (cpu_has(KernelPath::AVX2))
    benchmark::RegisterBenchmark("limit/int8/avx2_maddubs", limit_case<std::int32_t (*)(std::int64_t)>,
                                 &dot_peak_avx2_maddubs, kLimitMacsMaddubs, "macs_per_second");
  if (cpu_has(KernelPath::AVX512)) {
    const std::size_t weight_bytes_f32 = static_cast<std::size_t>(macs_dense) * 4;
    const std::size_t sizes[] = {16u << 10, weight_bytes_f32 / 4, weight_bytes_f32, 8u << 20};
    s.bandwidth_buffer.assign((8u << 20) / sizeof(float) + 64, 1.0f);
    for (std::size_t b : sizes)
      benchmark::RegisterBenchmark(("limit/read_bandwidth/" + std::to_string(b)).c_str(), bandwidth_case, b);
  }
#endif
}

}  // namespace
}  // namespace lmm::bench

int main(int argc, char** argv) {
  using namespace lmm;
  using namespace lmm::bench;
  Suite suite;
  g = &suite;
  bool quick = false;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--model" || a == "--raw" || a == "--holden" || a == "--int8") && i + 1 < argc) {
      (a == "--model"  ? suite.options.model
       : a == "--raw"  ? suite.options.raw
       : a == "--int8" ? suite.options.int8
                       : suite.options.holden) = argv[++i];
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: lmm_bench --model model.lmm --raw raw.lmm [--int8 model_int8.lmm] [--holden holden.lmm] [--quick]\n"
          "                 [benchmark flags]\n"
          "  --model  a float32 model (its network also runs the peers); --int8 the same network quantised\n");
      benchmark::Initialize(&argc, argv);
      return 0;
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (suite.options.model.empty() || suite.options.raw.empty()) {
    std::fprintf(stderr, "usage: lmm_bench --model model.lmm --raw raw.lmm [--holden holden.lmm] [benchmark flags]\n");
    return 2;
  }
  for (KernelPath p : available_kernel_paths()) {
    suite.models[kernel_path_name(p)] = load(suite.options.model, p, true);
    suite.models[std::string(kernel_path_name(p)) + "/dense"] = load(suite.options.model, p, false);
    if (!suite.options.holden.empty())
      suite.models[std::string("holden/") + kernel_path_name(p)] = load(suite.options.holden, p, true);
    if (!suite.options.int8.empty()) {
      suite.models[std::string("int8/") + kernel_path_name(p)] = load(suite.options.int8, p, true);
    }
  }
  suite.raw = load(suite.options.raw, KernelPath::Scalar, true);
  const Model& m = *suite.models.at("scalar");
  if (m.network(NetworkRole::Decompressor) == nullptr || m.network(NetworkRole::Decompressor)->has_int8_layers()) {
    std::fprintf(stderr, "lmm_bench: --model must be a float32 model (give an int8 one with --int8)\n");
    return 1;
  }
  if (m.database().frames != suite.raw->database().frames || m.pose_size() != suite.raw->pose_size()) {
    std::fprintf(stderr, "lmm_bench: %s and %s are not the same database\n", suite.options.model.c_str(),
                 suite.options.raw.c_str());
    return 1;
  }
  const std::uint32_t frames = m.database().frames;
  std::mt19937 rng(42);
  suite.sequential_frames.resize(frames);
  std::iota(suite.sequential_frames.begin(), suite.sequential_frames.end(), 0u);
  suite.random_frames = suite.sequential_frames;
  std::shuffle(suite.random_frames.begin(), suite.random_frames.end(), rng);
  suite.rows = std::min<std::size_t>(frames, 4096);
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  suite.peer_inputs.resize(suite.rows * (xs + zs));
  for (std::size_t r = 0; r < suite.rows; ++r) {
    database_features(m, suite.random_frames[r], Span<float>(suite.peer_inputs.data() + r * (xs + zs), xs));
    database_latent(m, suite.random_frames[r], Span<float>(suite.peer_inputs.data() + r * (xs + zs) + xs, zs));
  }
  suite.net = plain_network(m, NetworkRole::Decompressor);
  suite.holden_loop = std::make_unique<HoldenLoop>(suite.net);
  suite.eigen = std::make_unique<EigenPeer>(suite.net, 1024);
  if (!suite.options.holden.empty()) {
    suite.holden = load(suite.options.holden, KernelPath::Scalar, true);
    suite.holden_net = plain_network(*suite.holden, NetworkRole::Decompressor);
    // The reference network takes normalised features and a latent: unit normal inputs.
    std::normal_distribution<float> unit(0.0f, 1.0f);
    suite.holden_inputs.resize(4096 * suite.holden_net.inputs.front());
    for (float& v : suite.holden_inputs) v = unit(rng);
    for (std::size_t i = 0; i < suite.holden_inputs.size(); ++i) {
      const std::size_t c = i % suite.holden_net.inputs.front();
      suite.holden_inputs[i] = suite.holden_net.in_mean[c] + suite.holden_inputs[i] * suite.holden_net.in_std[c];
    }
    suite.holden_loop_ref = std::make_unique<HoldenLoop>(suite.holden_net);
    suite.eigen_ref = std::make_unique<EigenPeer>(suite.holden_net, 1);
  }
  register_all(quick);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::AddCustomContext("model", suite.options.model);
  benchmark::AddCustomContext("raw", suite.options.raw);
  benchmark::AddCustomContext("kernel_paths", [] {
    std::string s;
    for (KernelPath p : available_kernel_paths()) s += std::string(s.empty() ? "" : " ") + kernel_path_name(p);
    return s;
  }());
  benchmark::AddCustomContext("lmm_flags", LMM_BENCH_FLAGS);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
