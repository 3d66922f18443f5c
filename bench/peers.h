// Peers of the lmm kernels on the same network, each given its best chance (compiled -O3
// -march=native in peers.cpp): the reference implementation's way of evaluating an MLP
// (input-major weights, one axpy per non-zero input), and Eigen.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

namespace lmm::bench {

// A float MLP as plain arrays: weights[l] is outputs x inputs (row-major), ReLU between layers,
// input normalisation before and output de-normalisation after, as in the model file.
struct PlainNetwork {
  std::vector<std::vector<float>> weights, biases;
  std::vector<std::size_t> inputs, outputs;
  std::vector<float> in_mean, in_std, out_mean, out_std;
};

class HoldenLoop {
 public:
  explicit HoldenLoop(const PlainNetwork& net);
  void evaluate(const float* in, float* out);

 private:
  std::vector<std::vector<float>> w_;  // input-major: w[i * outputs + j]
  PlainNetwork net_;
  std::vector<std::vector<float>> act_;
};

class EigenPeer {
 public:
  explicit EigenPeer(const PlainNetwork& net, std::size_t max_batch);
  ~EigenPeer();
  void evaluate(const float* in, float* out);
  // in: rows x inputs, out: rows x outputs, row-major
  void evaluate_batch(const float* in, float* out, std::size_t rows);
  static bool available();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lmm::bench
