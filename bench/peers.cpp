#include "peers.h"

#include <algorithm>

#if defined(LMM_HAVE_EIGEN)
#include <Eigen/Dense>
#endif

namespace lmm::bench {

HoldenLoop::HoldenLoop(const PlainNetwork& net) : net_(net) {
  for (std::size_t l = 0; l < net.weights.size(); ++l) {
    std::vector<float> t(net.inputs[l] * net.outputs[l]);
    for (std::size_t o = 0; o < net.outputs[l]; ++o)
      for (std::size_t i = 0; i < net.inputs[l]; ++i) t[i * net.outputs[l] + o] = net.weights[l][o * net.inputs[l] + i];
    w_.push_back(std::move(t));
    act_.emplace_back(net.outputs[l]);
  }
  act_.emplace_back(net.inputs[0]);
}

// The reference implementation's loop: bias, then for each non-zero input one axpy over the
// outputs (weights stored input-major), then ReLU.
void HoldenLoop::evaluate(const float* in, float* out) {
  std::vector<float>& x = act_.back();
  for (std::size_t i = 0; i < net_.inputs[0]; ++i) x[i] = (in[i] - net_.in_mean[i]) / net_.in_std[i];
  const float* src = x.data();
  const std::size_t layers = w_.size();
  for (std::size_t l = 0; l < layers; ++l) {
    float* dst = act_[l].data();
    const std::size_t n_in = net_.inputs[l], n_out = net_.outputs[l];
    const float* w = w_[l].data();
    for (std::size_t j = 0; j < n_out; ++j) dst[j] = net_.biases[l][j];
    for (std::size_t i = 0; i < n_in; ++i) {
      const float v = src[i];
      if (v != 0.0f) {
        const float* row = w + i * n_out;
        for (std::size_t j = 0; j < n_out; ++j) dst[j] += v * row[j];
      }
    }
    if (l + 1 < layers)
      for (std::size_t j = 0; j < n_out; ++j) dst[j] = std::max(dst[j], 0.0f);
    src = dst;
  }
  const std::size_t n = net_.outputs.back();
  for (std::size_t j = 0; j < n; ++j) out[j] = src[j] * net_.out_std[j] + net_.out_mean[j];
}

#if defined(LMM_HAVE_EIGEN)
struct EigenPeer::Impl {
  using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using ColMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
  std::vector<Matrix> w;
  std::vector<Eigen::VectorXf> b;
  Eigen::VectorXf in_mean, in_inv_std, out_mean, out_std;
  std::vector<Eigen::VectorXf> act;
  std::vector<ColMatrix> batch_act;
  ColMatrix batch_in;
};

EigenPeer::EigenPeer(const PlainNetwork& net, std::size_t max_batch) : impl_(std::make_unique<Impl>()) {
  for (std::size_t l = 0; l < net.weights.size(); ++l) {
    impl_->w.push_back(Eigen::Map<const Impl::Matrix>(net.weights[l].data(), Eigen::Index(net.outputs[l]),
                                                      Eigen::Index(net.inputs[l])));
    impl_->b.push_back(Eigen::Map<const Eigen::VectorXf>(net.biases[l].data(), Eigen::Index(net.outputs[l])));
    impl_->act.emplace_back(Eigen::Index(net.outputs[l]));
    impl_->batch_act.emplace_back(Eigen::Index(net.outputs[l]), Eigen::Index(max_batch));
  }
  const Eigen::Index n_in = Eigen::Index(net.inputs[0]), n_out = Eigen::Index(net.outputs.back());
  impl_->in_mean = Eigen::Map<const Eigen::VectorXf>(net.in_mean.data(), n_in);
  impl_->in_inv_std = Eigen::Map<const Eigen::VectorXf>(net.in_std.data(), n_in).cwiseInverse();
  impl_->out_mean = Eigen::Map<const Eigen::VectorXf>(net.out_mean.data(), n_out);
  impl_->out_std = Eigen::Map<const Eigen::VectorXf>(net.out_std.data(), n_out);
  impl_->batch_in.resize(n_in, Eigen::Index(max_batch));
  impl_->act.emplace_back(n_in);
}

EigenPeer::~EigenPeer() = default;
bool EigenPeer::available() { return true; }

void EigenPeer::evaluate(const float* in, float* out) {
  Impl& m = *impl_;
  Eigen::VectorXf& x = m.act.back();
  x = (Eigen::Map<const Eigen::VectorXf>(in, m.in_mean.size()) - m.in_mean).cwiseProduct(m.in_inv_std);
  const Eigen::VectorXf* src = &x;
  const std::size_t layers = m.w.size();
  for (std::size_t l = 0; l < layers; ++l) {
    m.act[l].noalias() = m.w[l] * *src;
    m.act[l] += m.b[l];
    if (l + 1 < layers) m.act[l] = m.act[l].cwiseMax(0.0f);
    src = &m.act[l];
  }
  Eigen::Map<Eigen::VectorXf>(out, m.out_mean.size()) = src->cwiseProduct(m.out_std) + m.out_mean;
}

void EigenPeer::evaluate_batch(const float* in, float* out, std::size_t rows) {
  Impl& m = *impl_;
  const Eigen::Index n = Eigen::Index(rows);
  // Row-major rows x inputs is column-major inputs x rows: characters are columns.
  Eigen::Map<const Impl::ColMatrix> X(in, m.in_mean.size(), n);
  auto Xn = m.batch_in.leftCols(n);
  Xn = (X.colwise() - m.in_mean).array().colwise() * m.in_inv_std.array();
  const std::size_t layers = m.w.size();
  for (std::size_t l = 0; l < layers; ++l) {
    auto A = m.batch_act[l].leftCols(n);
    if (l == 0) {
      A.noalias() = m.w[l] * Xn;
    } else {
      A.noalias() = m.w[l] * m.batch_act[l - 1].leftCols(n);
    }
    A.colwise() += m.b[l];
    if (l + 1 < layers) A = A.cwiseMax(0.0f);
  }
  Eigen::Map<Impl::ColMatrix> Y(out, m.out_mean.size(), n);
  Y = (m.batch_act.back().leftCols(n).array().colwise() * m.out_std.array()).colwise() + m.out_mean.array();
}
#else
struct EigenPeer::Impl {};
EigenPeer::EigenPeer(const PlainNetwork&, std::size_t) {}
EigenPeer::~EigenPeer() = default;
bool EigenPeer::available() { return false; }
void EigenPeer::evaluate(const float*, float*) {}
void EigenPeer::evaluate_batch(const float*, float*, std::size_t) {}
#endif

}  // namespace lmm::bench
