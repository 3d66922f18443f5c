// lmm's benchmark suite (Google Benchmark). Every case runs on the same model and data in one
// process: the raw pose database lookup, lmm's decompression on every kernel path this CPU
// runs (single pose and batches), the model's stepper and projector when it has them, the peers
// on the same network, and the machine's limits.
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
#include "experiments.h"
#include "format/inspect.h"
#include "limits.h"
#include "lmm/lmm.h"
#include "peers.h"

namespace lmm::bench {
namespace {

struct Options {
  std::string model, raw, holden, int8, int8_all;
  bool quick = false;
  std::vector<char*> benchmark_args;  // argv[0] and what the suite does not take, for Google Benchmark
};

constexpr std::size_t kBatches[] = {1, 8, 64, 256, 1024};
// --quick leaves the scalar path's batches above this out.
constexpr std::size_t kQuickScalarMaxBatch = 64;
// Database rows (random frames) the peers and the given-input cases cycle through.
constexpr std::size_t kInputRows = 4096;
// Rows the reference evaluates to count the multiply-adds a zero-skipping kernel does.
constexpr std::size_t kSparsityRows = 512;
// The batch the stepper and projector cases run besides single rows.
constexpr std::size_t kMatchingBatch = 256;
// The Eigen peer's largest batch.
constexpr std::size_t kEigenMaxBatch = 1024;
constexpr unsigned kSeed = 42;

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "lmm_bench: %s\n", message.c_str());
  std::exit(1);
}

PlainNetwork plain_network(const Model& m, NetworkRole role) {
  detail::FloatNetworkView net;
  const Status s = detail::float_network_view(m, role, &net);
  if (!s) die(s.message());
  PlainNetwork p;
  for (const detail::DenseView& d : net.layers) {
    p.weights.emplace_back(d.weights.begin(), d.weights.end());
    p.biases.emplace_back(d.bias.begin(), d.bias.end());
    p.inputs.push_back(d.inputs);
    p.outputs.push_back(d.outputs);
  }
  p.in_mean.assign(net.input_mean.begin(), net.input_mean.end());
  p.in_std.assign(net.input_std.begin(), net.input_std.end());
  p.out_mean.assign(net.output_mean.begin(), net.output_mean.end());
  p.out_std.assign(net.output_std.begin(), net.output_std.end());
  return p;
}

// Multiply-adds per row actually done by a kernel that skips the zero inputs of layers after a
// ReLU, measured with the reference evaluator on the given inputs (rows x the network's inputs).
double sparse_macs(const Model& m, NetworkRole role, const std::vector<float>& inputs, std::size_t rows,
                   double* nonzero_fraction) {
  const NetworkInfo& info = *m.network(role);
  const std::size_t width = info.inputs();
  double macs = 0.0, nz_sum = 0.0, nz_count = 0.0;
  std::vector<std::vector<double>> act;
  for (std::size_t r = 0; r < rows; ++r) {
    const Status s =
        detail::reference_float_activations(m, role, Span<const float>(inputs.data() + r * width, width), &act);
    if (!s) die(s.message());
    for (std::size_t l = 0; l < info.layers.size(); ++l) {
      const LayerInfo& layer = info.layers[l];
      std::size_t active = layer.inputs;
      if (l > 0) {
        active =
            static_cast<std::size_t>(std::count_if(act[l].begin(), act[l].end(), [](double x) { return x != 0.0; }));
        nz_sum += double(active) / double(layer.inputs);
        nz_count += 1.0;
      }
      macs += double(active) * double(layer.outputs);
    }
  }
  *nonzero_fraction = nz_count > 0 ? nz_sum / nz_count : 1.0;
  return macs / double(rows);
}

double dense_macs(const Model& m, NetworkRole role = NetworkRole::Decompressor) {
  return double(m.network(role)->multiply_adds());
}

// The multiply-adds of the network's int8 layers (the rest are float32): report.py bounds a
// pose by both peaks and both weight sizes.
double int8_macs(const Model& m, NetworkRole role = NetworkRole::Decompressor) {
  double macs = 0.0;
  for (const LayerInfo& l : m.network(role)->layers)
    if (l.dtype == DType::I8) macs += double(l.inputs) * double(l.outputs);
  return macs;
}

void fail(benchmark::State& state, const Status& s) { state.SkipWithError(s.message().c_str()); }

struct Suite {
  Options options;
  std::map<std::string, std::unique_ptr<Model>> models;  // key: path name (+ "/dense")
  std::unique_ptr<Model> raw;
  std::unique_ptr<Model> holden;
  const Model* model = nullptr;  // the float32 model on the scalar path
  std::vector<std::uint32_t> random_frames, sequential_frames;
  std::vector<float> x_rows, z_rows;  // x and z of the database's random frames: the stepper's and projector's inputs
  std::vector<float> holden_inputs;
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
  if (!m) die(m.status().message());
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
  const Span<const float> rows = detail::database_y_f32(raw);
  if (rows.size() == 0) return fail(state, Status(ErrorCode::MissingData, "--raw has no float32 y"));
  const std::size_t cols = raw.pose_size();
  std::vector<float> y(cols);
  std::size_t k = 0;
  for (auto _ : state) {
    const std::uint32_t f = g->random_frames[k++ % g->random_frames.size()];
    std::memcpy(y.data(), rows.data() + std::size_t(f) * cols, cols * sizeof(float));
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
}

// One pose per call, of a random database frame (or, with same_frame, of one frame every call:
// its x and z stay in cache, so the difference to the random case is the database row's fetch).
void lmm_single_frames(benchmark::State& state, const Model* m, bool decode, double macs, bool same_frame) {
  Workspace ws(*m);
  std::vector<float> y(m->pose_size());
  Pose pose(m->skeleton());
  std::size_t k = 0;
  const std::size_t cycle = same_frame ? 1 : g->random_frames.size();
  for (auto _ : state) {
    const std::uint32_t f = g->random_frames[k++ % cycle];
    Status s = decompress_frame(*m, f, ws, y);
    if (s && decode) s = decode_local_pose(*m, y, pose);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["batch"] = 1;
  state.counters["macs_per_pose"] = macs;
  state.counters["int8_macs_per_pose"] = int8_macs(*m);
}

void lmm_single(benchmark::State& state, const Model* m, bool decode, double macs) {
  lmm_single_frames(state, m, decode, macs, false);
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
  state.counters["int8_macs_per_pose"] = int8_macs(*m);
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

// The Stepper (x, z -> x_next, z_next) or the Projector (x -> x, z) on `n` database rows per
// call, cycling through the random frames' rows.
void lmm_matching(benchmark::State& state, const Model* m, NetworkRole role, std::size_t n, double macs) {
  Workspace ws(*m, n);
  const std::size_t xs = m->feature_size(), zs = m->latent_size();
  std::vector<float> x_out(n * xs), z_out(n * zs);
  std::size_t k = 0;
  for (auto _ : state) {
    const std::size_t start = (k++ * n) % (g->rows - n + 1);
    const Span<const float> x(g->x_rows.data() + start * xs, n * xs), z(g->z_rows.data() + start * zs, n * zs);
    const Status s = role == NetworkRole::Stepper ? step_batch(*m, n, x, z, ws, x_out, z_out)
                                                  : project_batch(*m, n, x, ws, x_out, z_out);
    if (!s) return fail(state, s);
    benchmark::DoNotOptimize(x_out.data());
    benchmark::DoNotOptimize(z_out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["batch"] = double(n);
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

constexpr std::int64_t kLimitRounds = 1 << 16;  // per iteration of a limit case

template <class Fn>
void limit_case(benchmark::State& state, Fn fn, std::int64_t macs_per_round, const char* unit) {
  for (auto _ : state) benchmark::DoNotOptimize(fn(kLimitRounds));
  state.counters[unit] = benchmark::Counter(double(state.iterations()) * double(kLimitRounds) * double(macs_per_round),
                                            benchmark::Counter::kIsRate);
}

#if defined(__x86_64__)
// Each bandwidth iteration reads about this many bytes (whole passes over its buffer).
constexpr std::size_t kBandwidthBytesPerIteration = std::size_t(64) << 20;
constexpr std::size_t kBandwidthSmallBuffer = std::size_t(16) << 10;  // inside L1
constexpr std::size_t kBandwidthLargeBuffer = std::size_t(8) << 20;   // beyond L2
constexpr std::size_t kBandwidthSlackFloats = 64;                     // allocated past the largest buffer

void bandwidth_case(benchmark::State& state, std::size_t bytes) {
  const std::size_t floats = bytes / sizeof(float);
  const std::int64_t passes = std::max<std::int64_t>(1, std::int64_t(kBandwidthBytesPerIteration / bytes));
  const float* data = g->bandwidth_buffer.data();
  read_bandwidth(data, floats, 1);  // warm the caches
  for (auto _ : state) benchmark::DoNotOptimize(read_bandwidth(data, floats, passes));
  const std::size_t read = floats / kBandwidthChunkFloats * kBandwidthChunkFloats * sizeof(float);
  state.counters["bytes_per_second"] =
      benchmark::Counter(double(state.iterations()) * double(passes) * double(read), benchmark::Counter::kIsRate);
  state.counters["buffer_bytes"] = double(bytes);
}

// The machine's limits: each the peak of one instruction, registered when the CPU runs the path
// `needs`, and the bound report.py puts the cases of the paths in `bounds` against (it reads
// which from the results' context, kernel_path_limits).
template <class Fn>
struct Limit {
  const char* name;  // limit/<kind>/<name>
  KernelPath needs;
  Fn fn;
  std::int64_t macs_per_round;
  std::vector<KernelPath> bounds;
};
using FmaFn = float (*)(std::int64_t);
using DotFn = std::int32_t (*)(std::int64_t);

const Limit<FmaFn> kFmaLimits[] = {
    {"avx512", KernelPath::AVX512, &fma_peak_avx512, kLimitMacsAvx512, {KernelPath::AVX512}},
    {"avx2", KernelPath::AVX2, &fma_peak_avx2, kLimitMacsAvx2, {KernelPath::AVX2}},
    {"sse", KernelPath::SSE2, &fma_peak_sse, kLimitMacsSse, {KernelPath::Scalar, KernelPath::SSE2, KernelPath::SSE41}},
};
const Limit<DotFn> kDotLimits[] = {
    {"vnni512", KernelPath::AVX512VNNI, &dot_peak_vnni512, kLimitMacsVnni512, {KernelPath::AVX512VNNI}},
    {"vnni256", KernelPath::AVX512VNNI, &dot_peak_vnni256, kLimitMacsVnni256, {KernelPath::AVXVNNI}},
    {"avx512bw_maddubs", KernelPath::AVX512, &dot_peak_avx512bw_maddubs, kLimitMacsMaddubs512, {KernelPath::AVX512}},
    {"avx2_maddubs", KernelPath::AVX2, &dot_peak_avx2_maddubs, kLimitMacsMaddubs, {KernelPath::AVX2}},
};

// Registers the limits this CPU runs; returns "lmm/<path>=limit/fma/<name> lmm_int8/<path>=...".
std::string register_limits(double macs_dense) {
  std::string bounds;
  const auto add = [&bounds](const char* cases, const std::string& limit, const std::vector<KernelPath>& paths) {
    for (KernelPath p : paths)
      bounds += std::string(bounds.empty() ? "" : " ") + cases + "/" + kernel_path_name(p) + "=" + limit;
  };
  for (const Limit<FmaFn>& l : kFmaLimits) {
    if (!kernel_path_available(l.needs)) continue;
    const std::string name = std::string("limit/fma/") + l.name;
    benchmark::RegisterBenchmark(name.c_str(), limit_case<FmaFn>, l.fn, l.macs_per_round, "macs_per_second");
    add("lmm", name, l.bounds);
  }
  for (const Limit<DotFn>& l : kDotLimits) {
    if (!kernel_path_available(l.needs)) continue;
    const std::string name = std::string("limit/int8/") + l.name;
    benchmark::RegisterBenchmark(name.c_str(), limit_case<DotFn>, l.fn, l.macs_per_round, "macs_per_second");
    add("lmm_int8", name, l.bounds);
  }
  if (kernel_path_available(KernelPath::AVX512)) {  // read_bandwidth is AVX-512 code
    const std::size_t weight_bytes_f32 = static_cast<std::size_t>(macs_dense) * sizeof(float);
    const std::size_t sizes[] = {kBandwidthSmallBuffer, weight_bytes_f32 / 4, weight_bytes_f32, kBandwidthLargeBuffer};
    g->bandwidth_buffer.assign(kBandwidthLargeBuffer / sizeof(float) + kBandwidthSlackFloats, 1.0f);
    for (std::size_t b : sizes)
      benchmark::RegisterBenchmark(("limit/read_bandwidth/" + std::to_string(b)).c_str(), bandwidth_case, b);
  }
  return bounds;
}
#endif

void register_lmm(const std::vector<KernelPath>& paths, bool quick, double macs_sparse, double macs_dense) {
  Suite& s = *g;
  for (KernelPath p : paths) {
    const std::string name = kernel_path_name(p);
    const Model* sparse = s.models.at(name).get();
    const Model* dense = s.models.at(name + "/dense").get();
    benchmark::RegisterBenchmark(("lmm/" + name + "/single").c_str(), lmm_single, sparse, false, macs_sparse);
    benchmark::RegisterBenchmark(("lmm/" + name + "/single_dense").c_str(), lmm_single, dense, false, macs_dense);
    benchmark::RegisterBenchmark(("lmm/" + name + "/single+decode").c_str(), lmm_single, sparse, true, macs_sparse);
    for (std::size_t n : kBatches) {
      if (quick && p == KernelPath::Scalar && n > kQuickScalarMaxBatch) continue;
      // One row goes through the single-pose kernel, which skips zero inputs.
      benchmark::RegisterBenchmark(("lmm/" + name + "/batch/" + std::to_string(n)).c_str(), lmm_batch, sparse, n,
                                   n == 1 ? macs_sparse : macs_dense);
    }
  }
}

void register_peers(double macs_sparse, double macs_dense) {
  Suite& s = *g;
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
}

// `prefix`/<path>/single and batches on the int8 models loaded as `key`<path>: every path and
// batch (int8 kernels differ on every path: VNNI, AVX-VNNI, maddubs, ...), or with `targets` the
// paths and the batch the kernel targets name (the all-int8 twin).
void register_int8(const std::string& prefix, const std::string& key, bool quick, bool targets, double macs_dense) {
  Suite& s = *g;
  for (KernelPath p : available_kernel_paths()) {
    if (targets && p < KernelPath::AVX2) continue;
    const std::string name = kernel_path_name(p);
    const Model* sparse = s.models.at(key + name).get();
    std::string base = prefix;  // <prefix>/<path>/
    base.append("/").append(name).append("/");
    benchmark::RegisterBenchmark((base + "single").c_str(), lmm_single, sparse, false, macs_dense);
    // The experiment behind the single-pose limit: the same pose without the random row's fetch.
    if (p == available_kernel_paths().back())
      benchmark::RegisterBenchmark((base + "single_same_frame").c_str(), lmm_single_frames, sparse, false, macs_dense,
                                   true);
    for (std::size_t n : kBatches) {
      if (quick && p == KernelPath::Scalar && n > kQuickScalarMaxBatch) continue;
      if (targets && n != kMatchingBatch) continue;
      benchmark::RegisterBenchmark((base + "batch/" + std::to_string(n)).c_str(), lmm_batch, sparse, n, macs_dense);
    }
  }
}

// The scalar path and the best of `paths` (one path when they are the same).
std::vector<KernelPath> scalar_and_best(const std::vector<KernelPath>& paths) {
  if (paths.size() == 1) return paths;
  return {paths.front(), paths.back()};
}

// "<kind>/<path>/<role>/single" and ".../batch/<kMatchingBatch>" on the model loaded as `key`.
void register_matching_cases(const std::string& kind, const std::string& key, KernelPath path, NetworkRole role,
                             double single_macs, double batch_macs) {
  std::string prefix = kind;
  prefix.append("/").append(kernel_path_name(path)).append("/").append(network_role_name(role)).append("/");
  const Model* m = g->models.at(key).get();
  benchmark::RegisterBenchmark(std::string(prefix).append("single").c_str(), lmm_matching, m, role, std::size_t(1),
                               single_macs);
  if (g->rows >= kMatchingBatch)
    benchmark::RegisterBenchmark(std::string(prefix).append("batch/").append(std::to_string(kMatchingBatch)).c_str(),
                                 lmm_matching, m, role, kMatchingBatch, batch_macs);
}

// The stepper and the projector of --model (float32) and of --int8, each where that model has
// the network (of its kind: float32 layers only in --model, int8 layers in --int8), on the
// scalar and the best path, single rows and batches of kMatchingBatch.
void register_matching(const std::vector<KernelPath>& float_paths) {
  Suite& s = *g;
  for (NetworkRole role : {NetworkRole::Stepper, NetworkRole::Projector}) {
    const NetworkInfo* net = s.model->network(role);
    if (net && !net->has_int8_layers()) {
      const std::vector<float>& inputs = role == NetworkRole::Stepper ? s.peer_inputs : s.x_rows;
      double nz = 1.0;
      const double sparse = sparse_macs(*s.model, role, inputs, std::min(s.rows, kSparsityRows), &nz);
      const double dense = dense_macs(*s.model, role);
      std::printf("%s: %.0f multiply-adds dense, %.0f when skipping zero inputs (%.1f%% non-zero)\n",
                  network_role_name(role), dense, sparse, 100.0 * nz);
      for (KernelPath p : scalar_and_best(float_paths))
        register_matching_cases("lmm", kernel_path_name(p), p, role, sparse, dense);
    }
    if (s.options.int8.empty()) continue;
    const Model& int8 = *s.models.at(std::string("int8/").append(kernel_path_name(KernelPath::Scalar)));
    const NetworkInfo* net8 = int8.network(role);
    if (!net8 || !net8->has_int8_layers()) continue;
    const double dense = dense_macs(int8, role);
    for (KernelPath p : scalar_and_best(available_kernel_paths()))
      register_matching_cases("lmm_int8", std::string("int8/").append(kernel_path_name(p)), p, role, dense, dense);
  }
}

void register_holden(const std::vector<KernelPath>& paths) {
  Suite& s = *g;
  double hnz = 1.0;
  const double h_sparse = sparse_macs(*s.holden, NetworkRole::Decompressor, s.holden_inputs, kSparsityRows, &hnz);
  const double h_dense = dense_macs(*s.holden);
  std::printf("reference network: %.0f multiply-adds dense, %.0f skipping zeros (%.1f%% non-zero)\n", h_dense, h_sparse,
              100 * hnz);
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

// Registers every case; returns the limits' bounds for the context (register_limits).
std::string register_all() {
  Suite& s = *g;
  // The float cases run on the paths with float kernels of their own (not the int8-only ones).
  std::vector<KernelPath> paths;
  for (KernelPath p : available_kernel_paths())
    if (detail::kernel_path_has_own_float_kernels(p)) paths.push_back(p);
  double nz = 1.0;
  const double macs_sparse =
      sparse_macs(*s.model, NetworkRole::Decompressor, s.peer_inputs, std::min(s.rows, kSparsityRows), &nz);
  const double macs_dense = dense_macs(*s.model);
  std::printf(
      "decompressor: %.0f multiply-adds dense, %.0f when skipping zero inputs (%.1f%% of hidden inputs non-zero)\n",
      macs_dense, macs_sparse, 100.0 * nz);

  benchmark::RegisterBenchmark("raw_lookup/sequential", raw_lookup, false);
  benchmark::RegisterBenchmark("raw_lookup/random", raw_lookup, true);
  benchmark::RegisterBenchmark("raw_copy_y/random", raw_copy);
  register_lmm(paths, s.options.quick, macs_sparse, macs_dense);
  register_peers(macs_sparse, macs_dense);
  if (!s.options.int8.empty()) register_int8("lmm_int8", "int8/", s.options.quick, false, macs_dense);
  if (!s.options.int8_all.empty()) register_int8("lmm_int8_all", "int8_all/", s.options.quick, true, macs_dense);
  register_matching(paths);
  if (s.holden) register_holden(paths);
#if defined(__x86_64__)
  std::string bounds = register_limits(macs_dense);
#else
  std::string bounds;
#endif
  if (!s.options.int8.empty() || !s.options.int8_all.empty()) {
    // On the all-int8 twin when there is one (its first layer is int8 too). The paths the kernel
    // targets name (and ARM's): the narrow ones' kernels are not what limits a pose.
    const std::string key = s.options.int8_all.empty() ? "int8/" : "int8_all/";
    std::vector<PathModel> int8_models;
    for (KernelPath p : available_kernel_paths())
      if (p != KernelPath::Scalar && p != KernelPath::SSE2 && p != KernelPath::SSE41)
        int8_models.push_back({p, s.models.at(key + kernel_path_name(p)).get()});
    register_kernel_experiments(int8_models, {available_kernel_paths().back()}, s.bandwidth_buffer.data(),
                                s.bandwidth_buffer.size());
  }
  // The float32 single-pose limit's experiment, on the best path with float kernels of its own.
  register_float_experiments({{paths.back(), s.models.at(kernel_path_name(paths.back())).get()}}, nz);
  return bounds;
}

// ---- main: parse, load and check, prepare, run -------------------------------------------

constexpr const char* kUsage =
    "usage: lmm_bench --model model.lmm --raw raw.lmm [--int8 model_int8.lmm] [--int8-all model_all_int8.lmm]\n"
    "                 [--holden holden.lmm] [--quick] [benchmark flags]\n";

// false when the suite only printed its help.
bool parse(int argc, char** argv, Options* o) {
  o->benchmark_args = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--model" || a == "--raw" || a == "--holden" || a == "--int8" || a == "--int8-all") && i + 1 < argc) {
      (a == "--model"      ? o->model
       : a == "--raw"      ? o->raw
       : a == "--int8"     ? o->int8
       : a == "--int8-all" ? o->int8_all
                           : o->holden) = argv[++i];
    } else if (a == "--quick") {
      o->quick = true;
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "%s  --model     a float32 model (its network also runs the peers)\n"
          "  --int8      the same network quantised (lmm_train quantise: its first layer stays float32)\n"
          "  --int8-all  the same network with every layer int8 (lmm_train quantise --all-int8): the kernel\n"
          "              targets' second network, and the kernel experiments' (experiments.cpp)\n",
          kUsage);
      benchmark::Initialize(&argc, argv);
      return false;
    } else {
      o->benchmark_args.push_back(argv[i]);
    }
  }
  return true;
}

// Loads every model on every available path; exits with a message when they do not fit together.
void load_and_check(Suite& suite) {
  const Options& o = suite.options;
  for (KernelPath p : available_kernel_paths()) {
    const std::string name = kernel_path_name(p);
    suite.models[name] = load(o.model, p, true);
    suite.models[name + "/dense"] = load(o.model, p, false);
    if (!o.holden.empty()) suite.models["holden/" + name] = load(o.holden, p, true);
    if (!o.int8.empty()) suite.models["int8/" + name] = load(o.int8, p, true);
    if (!o.int8_all.empty()) suite.models["int8_all/" + name] = load(o.int8_all, p, true);
  }
  suite.raw = load(o.raw, KernelPath::Scalar, true);
  suite.model = suite.models.at(kernel_path_name(KernelPath::Scalar)).get();
  const Model& m = *suite.model;
  if (m.network(NetworkRole::Decompressor) == nullptr || m.network(NetworkRole::Decompressor)->has_int8_layers())
    die("--model must be a float32 model (give an int8 one with --int8)");
  if (m.database().frames != suite.raw->database().frames || m.pose_size() != suite.raw->pose_size())
    die(o.model + " and " + o.raw + " are not the same database");
  if (!o.holden.empty()) suite.holden = load(o.holden, KernelPath::Scalar, true);
}

// The frames and inputs the cases cycle through, and the peers.
void prepare(Suite& suite) {
  const Model& m = *suite.model;
  const std::uint32_t frames = m.database().frames;
  std::mt19937 rng(kSeed);
  suite.sequential_frames.resize(frames);
  std::iota(suite.sequential_frames.begin(), suite.sequential_frames.end(), 0u);
  suite.random_frames = suite.sequential_frames;
  std::shuffle(suite.random_frames.begin(), suite.random_frames.end(), rng);
  suite.rows = std::min<std::size_t>(frames, kInputRows);
  const std::size_t xs = m.feature_size(), zs = m.latent_size();
  suite.peer_inputs.resize(suite.rows * (xs + zs));
  suite.x_rows.resize(suite.rows * xs);
  suite.z_rows.resize(suite.rows * zs);
  for (std::size_t r = 0; r < suite.rows; ++r) {
    database_features(m, suite.random_frames[r], Span<float>(suite.x_rows.data() + r * xs, xs));
    database_latent(m, suite.random_frames[r], Span<float>(suite.z_rows.data() + r * zs, zs));
    std::copy_n(suite.x_rows.data() + r * xs, xs, suite.peer_inputs.data() + r * (xs + zs));
    std::copy_n(suite.z_rows.data() + r * zs, zs, suite.peer_inputs.data() + r * (xs + zs) + xs);
  }
  suite.net = plain_network(m, NetworkRole::Decompressor);
  suite.holden_loop = std::make_unique<HoldenLoop>(suite.net);
  suite.eigen = std::make_unique<EigenPeer>(suite.net, kEigenMaxBatch);
  if (suite.holden) {
    suite.holden_net = plain_network(*suite.holden, NetworkRole::Decompressor);
    // The reference network takes normalised features and a latent: unit normal inputs.
    const std::size_t width = suite.holden_net.inputs.front();
    std::normal_distribution<float> unit(0.0f, 1.0f);
    suite.holden_inputs.resize(kInputRows * width);
    for (float& v : suite.holden_inputs) v = unit(rng);
    for (std::size_t i = 0; i < suite.holden_inputs.size(); ++i) {
      const std::size_t c = i % width;
      suite.holden_inputs[i] = suite.holden_net.in_mean[c] + suite.holden_inputs[i] * suite.holden_net.in_std[c];
    }
    suite.holden_loop_ref = std::make_unique<HoldenLoop>(suite.holden_net);
    suite.eigen_ref = std::make_unique<EigenPeer>(suite.holden_net, 1);
  }
}

// Runs the registered cases; the context records what the results were measured on.
void run(Suite& suite, const std::string& limit_bounds) {
  std::vector<char*>& args = suite.options.benchmark_args;
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  benchmark::AddCustomContext("model", suite.options.model);
  benchmark::AddCustomContext("raw", suite.options.raw);
  std::string paths;
  for (KernelPath p : available_kernel_paths()) paths += std::string(paths.empty() ? "" : " ") + kernel_path_name(p);
  benchmark::AddCustomContext("kernel_paths", paths);
  benchmark::AddCustomContext("kernel_path_limits", limit_bounds);
  benchmark::AddCustomContext("lmm_flags", LMM_BENCH_FLAGS);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}

}  // namespace
}  // namespace lmm::bench

int main(int argc, char** argv) {
  using namespace lmm::bench;
  Suite suite;
  g = &suite;
  if (!parse(argc, argv, &suite.options)) return 0;
  if (suite.options.model.empty() || suite.options.raw.empty()) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  load_and_check(suite);
  prepare(suite);
  run(suite, register_all());
  return 0;
}
