// The kernel experiments (experiments.h): what a whole-network case cannot separate.
//
//   experiment/int8_layer/<path>/single/<l>            one int8 layer's single-pose kernel, its
//                                                     weights in L2 (all of them, read once a call)
//   experiment/int8_layer/<path>/single/<l>/inputs<n>  the same outputs and passes on the first n
//                                                     inputs only: the weights fit in L1
//   experiment/int8_layer/<path>/batch/<l>/<rows>      the batch kernel on that layer, 12 or 256 rows
//   experiment/int8_layer/<path>/batch/<l>/inputs<n>/12  on the L1 cut: the register tiles alone
//   experiment/read_streams/<bytes>/<n>               reading a buffer of the layer's size as n
//                                                     runs side by side, as a pass over n blocks does
//   experiment/float_layer/<path>/single/<l>/<zeros>  a float32 layer that skips zero inputs, with
//                                                     none zero, or the network's share of zeros at
//                                                     random places or all at the end
//
// Times are per call; counters give the weights' bytes per second and the multiply-adds per second.
// The cut layers are for timing only: their outputs are not the network's.
#include "experiments.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "format/inspect.h"
#include "kernels/kernels.h"
#include "limits.h"
#include "util/aligned.h"

namespace lmm::bench {
namespace {

// Rows of the small batch: whole register tiles on every path (4 or 6 rows), each column
// block's weights read twice or three times from L1.
constexpr std::size_t kTileRows = 12;
constexpr std::size_t kBatchRows = 256;  // the suite's crowd batch
constexpr std::uint32_t kL1Inputs = 64;  // inputs of the L1 cut: 64 x 352 x 1 byte = 22 KB
constexpr unsigned kSeed = 7;

// `layer` on its first `inputs` inputs (a multiple of the group): every block keeps its first
// groups, so the kernel runs the same blocks and passes over fewer weights.
detail::PackedDenseI8 first_inputs(const detail::PackedDenseI8& layer, std::uint32_t inputs) {
  detail::PackedDenseI8 cut = layer;
  cut.inputs = cut.inputs_padded = inputs;
  cut.weights.assign(std::size_t(layer.outputs_padded) * inputs, 0);
  for (std::uint32_t b = 0; b < layer.block_count(); ++b)
    std::memcpy(cut.weights.data() + (cut.block(b) - cut.weights.data()), layer.block(b),
                std::size_t(cut.groups()) * layer.block_width(b) * detail::kInt8Group);
  return cut;
}

// Inputs in the layer's quantisation range (what a call sees; the int8 kernels are dense, so
// their time does not depend on the values).
std::vector<float> inputs_for(const detail::PackedDenseI8& layer, std::size_t rows) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<float> v(layer.qmin < 0 ? -1.0f : 0.0f, 1.0f);
  std::vector<float> in(rows * layer.inputs);
  const float range = layer.input_scale * float(layer.qmax);
  for (float& x : in) x = v(rng) * range;
  return in;
}

void set_counters(benchmark::State& state, const detail::PackedDenseI8& layer, std::size_t rows) {
  const double calls = double(state.iterations());
  state.counters["weight_bytes"] = double(layer.weights.size());
  state.counters["bytes_per_second"] =
      benchmark::Counter(calls * double(layer.weights.size()), benchmark::Counter::kIsRate);
  state.counters["macs_per_second"] = benchmark::Counter(
      calls * double(rows) * double(layer.inputs_padded) * double(layer.outputs_padded), benchmark::Counter::kIsRate);
  state.counters["rows"] = double(rows);
}

void int8_single(benchmark::State& state, const detail::KernelSet* set, const detail::PackedDenseI8& layer) {
  const std::vector<float> in = inputs_for(layer, 1);
  detail::AlignedVector<float> out(layer.outputs_padded);
  detail::AlignedVector<std::uint8_t> q(layer.inputs_padded);
  for (auto _ : state) {
    set->dense_i8_single(layer, in.data(), out.data(), q.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_counters(state, layer, 1);
}

void int8_batch(benchmark::State& state, const detail::KernelSet* set, const detail::PackedDenseI8& layer,
                std::size_t rows) {
  const std::vector<float> in = inputs_for(layer, rows);
  detail::AlignedVector<float> out(rows * layer.outputs_padded);
  detail::AlignedVector<std::uint8_t> q(rows * layer.inputs_padded);
  for (auto _ : state) {
    set->dense_i8_batch(layer, in.data(), layer.inputs, out.data(), layer.outputs_padded, rows, q.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_counters(state, layer, rows);
}

#if defined(__x86_64__)
constexpr std::int64_t kStreamPasses = 64;  // passes per iteration of a read_streams case

void streams_case(benchmark::State& state, const float* buffer, std::size_t bytes, std::size_t streams) {
  const std::size_t floats = bytes / sizeof(float);
  read_streams(buffer, floats, streams, 1);  // warm the caches
  for (auto _ : state) benchmark::DoNotOptimize(read_streams(buffer, floats, streams, kStreamPasses));
  const std::size_t read = floats / (streams * kStreamStepFloats) * streams * kStreamStepFloats * sizeof(float);
  state.counters["bytes_per_second"] = benchmark::Counter(
      double(state.iterations()) * double(kStreamPasses) * double(read), benchmark::Counter::kIsRate);
  state.counters["buffer_bytes"] = double(bytes);
  state.counters["streams"] = double(streams);
}
#endif

// Where a float input is zero: nowhere, at random places, or the last ones (the same count).
enum class Zeros { None, Random, Last };

void float_single(benchmark::State& state, const detail::KernelSet* set, const detail::PackedDense* layer,
                  double nonzero_fraction, Zeros zeros) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<float> v(0.1f, 1.0f);
  std::vector<float> in(layer->inputs);
  for (float& x : in) x = v(rng);
  std::vector<std::uint32_t> order(layer->inputs);
  for (std::uint32_t i = 0; i < layer->inputs; ++i) order[i] = i;
  if (zeros == Zeros::Random) std::shuffle(order.begin(), order.end(), rng);
  const auto nonzero = static_cast<std::uint32_t>(std::lround(nonzero_fraction * double(layer->inputs)));
  if (zeros != Zeros::None)
    for (std::uint32_t i = nonzero; i < layer->inputs; ++i) in[order[i]] = 0.0f;
  detail::AlignedVector<float> out(layer->outputs_padded);
  std::vector<std::uint32_t> indices(layer->inputs);
  for (auto _ : state) {
    set->dense_single(*layer, in.data(), out.data(), indices.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  const std::uint32_t read = zeros == Zeros::None ? layer->inputs : nonzero;  // rows of weights read
  const double bytes = double(read) * double(layer->outputs_padded) * sizeof(float);
  state.counters["weight_bytes"] = bytes;
  state.counters["bytes_per_second"] =
      benchmark::Counter(double(state.iterations()) * bytes, benchmark::Counter::kIsRate);
  state.counters["nonzero_inputs"] = double(read);
}

}  // namespace

void register_float_experiments(const std::vector<PathModel>& float_models, double nonzero_fraction) {
  for (const PathModel& pm : float_models) {
    const detail::PackedNetwork* net = detail::packed_network(*pm.model, NetworkRole::Decompressor);
    if (!net || net->int8()) continue;
    const detail::KernelSet* set = &detail::model_kernels(*pm.model);
    for (std::size_t l = 0; l < net->layers.size(); ++l) {
      const detail::PackedDense* layer = &net->layers[l];
      if (!layer->skip_zero_inputs) continue;
      const std::string prefix =
          std::string("experiment/float_layer/") + kernel_path_name(pm.path) + "/single/" + std::to_string(l) + "/";
      for (auto [name, zeros] : {std::pair{"no_zeros", Zeros::None}, std::pair{"zeros_random", Zeros::Random},
                                 std::pair{"zeros_last", Zeros::Last}})
        benchmark::RegisterBenchmark((prefix + name).c_str(), float_single, set, layer, nonzero_fraction, zeros);
    }
  }
}

void register_kernel_experiments(const std::vector<PathModel>& int8_models, const std::vector<KernelPath>& single_paths,
                                 const float* buffer, std::size_t buffer_floats) {
  std::size_t widest = 0;  // the largest int8 layer's weight bytes
  for (const PathModel& pm : int8_models) {
    const detail::PackedNetwork* net = detail::packed_network(*pm.model, NetworkRole::Decompressor);
    if (!net || !net->int8()) continue;
    const detail::KernelSet* set = &detail::model_kernels(*pm.model);
    const std::string prefix = std::string("experiment/int8_layer/") + kernel_path_name(pm.path) + "/";
    bool single = false;
    for (KernelPath p : single_paths) single = single || p == pm.path;
    for (std::size_t l = 0; l < net->steps.size(); ++l) {
      if (net->steps[l].is_float) continue;
      const detail::PackedDenseI8& layer = net->layers_i8[net->steps[l].index];
      const std::string single_name = prefix + "single/" + std::to_string(l);
      const std::string batch_name = prefix + "batch/" + std::to_string(l);
      const std::string cut = "/inputs" + std::to_string(kL1Inputs);
      if (single) {
        benchmark::RegisterBenchmark(single_name.c_str(), int8_single, set, layer);
        if (layer.inputs_padded > kL1Inputs)
          benchmark::RegisterBenchmark((single_name + cut).c_str(), int8_single, set, first_inputs(layer, kL1Inputs));
        widest = std::max(widest, layer.weights.size());
      }
      for (std::size_t rows : {kTileRows, kBatchRows})
        benchmark::RegisterBenchmark((batch_name + "/" + std::to_string(rows)).c_str(), int8_batch, set, layer, rows);
      if (layer.inputs_padded > kL1Inputs)
        benchmark::RegisterBenchmark((batch_name + cut + "/" + std::to_string(kTileRows)).c_str(), int8_batch, set,
                                     first_inputs(layer, kL1Inputs), kTileRows);
    }
  }
#if defined(__x86_64__)
  if (widest > 0 && kernel_path_available(KernelPath::AVX512) && widest / sizeof(float) <= buffer_floats)
    for (std::size_t n : {std::size_t(1), std::size_t(2), std::size_t(4)})
      benchmark::RegisterBenchmark(
          ("experiment/read_streams/" + std::to_string(widest) + "/" + std::to_string(n)).c_str(), streams_case, buffer,
          widest, n);
#else
  (void)widest;  // read_streams is AVX-512 code
  (void)buffer;
  (void)buffer_floats;
#endif
}

}  // namespace lmm::bench
