// The oracle (see lmm/reference.h). Written for obviousness, not speed.
#include "lmm/reference.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <new>
#include <string>
#include <vector>

#include "format/inspect.h"
#include "format/model_access.h"
#include "kernels/int8_rules.h"
#include "util/exceptions.h"

namespace lmm {
namespace {

double activate(double v, fb::Activation a) {
  switch (a) {
    case fb::Activation_ReLU: return v > 0.0 ? v : 0.0;
    case fb::Activation_ELU: return v > 0.0 ? v : std::exp(v) - 1.0;
    default: return v;
  }
}

float activate_f32(float v, fb::Activation a) {
  switch (a) {
    case fb::Activation_ReLU: return v > 0.0f ? v : 0.0f;
    case fb::Activation_ELU: return v > 0.0f ? v : std::exp(v) - 1.0f;
    default: return v;
  }
}

// With `layers`, each layer's input and the last layer's output are kept there too.
std::vector<double> float_network(const fb::Network* net, Span<const float> input,
                                  std::vector<std::vector<double>>* layers = nullptr) {
  std::vector<double> v(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
    v[i] = (double(input[i]) - net->input_mean()->Get(i)) / net->input_std()->Get(i);
  if (layers) layers->push_back(v);
  for (const fb::Dense* d : *net->layers()) {
    const float* w = d->weight()->f32()->data();
    std::vector<double> next(d->outputs());
    for (std::uint32_t o = 0; o < d->outputs(); ++o) {
      double acc = d->bias()->Get(o);
      for (std::uint32_t i = 0; i < d->inputs(); ++i) acc += double(w[std::size_t(o) * d->inputs() + i]) * v[i];
      next[o] = activate(acc, d->activation());
    }
    v = std::move(next);
    if (layers) layers->push_back(v);
  }
  for (std::size_t o = 0; o < v.size(); ++o) v[o] = v[o] * net->output_std()->Get(o) + net->output_mean()->Get(o);
  return v;
}

// The format's int8 arithmetic (kernels/int8_rules.h), every float operation rounded to float32
// in its order (float32 layers among the int8 ones take and give float activations).
std::vector<float> int8_network(const fb::Network* net, Span<const float> input) {
  std::vector<float> v(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
    v[i] = (input[i] - net->input_mean()->Get(i)) / net->input_std()->Get(i);
  for (const fb::Dense* d : *net->layers()) {
    if (d->weight()->dtype() == fb::DType_F32) {
      // A float32 layer among int8 ones: float in, float out (summed in double, then rounded).
      const float* w = d->weight()->f32()->data();
      std::vector<float> next(d->outputs());
      for (std::uint32_t o = 0; o < d->outputs(); ++o) {
        double acc = d->bias()->Get(o);
        for (std::uint32_t i = 0; i < d->inputs(); ++i) acc += double(w[std::size_t(o) * d->inputs() + i]) * v[i];
        next[o] = activate_f32(static_cast<float>(acc), d->activation());
      }
      v = std::move(next);
      continue;
    }
    const fb::ActivationQuant* quant = d->input_quant();
    const float in_scale = quant->scale();
    const float inv_scale = detail::inverse_scale(in_scale);
    std::vector<std::int32_t> q(d->inputs());
    for (std::uint32_t i = 0; i < d->inputs(); ++i)
      q[i] = static_cast<std::int32_t>(detail::quantise(v[i], inv_scale, quant->qmin(), quant->qmax()));
    const std::int8_t* w = d->weight()->i8()->data();
    std::vector<float> next(d->outputs());
    for (std::uint32_t o = 0; o < d->outputs(); ++o) {
      std::int32_t acc = 0;
      for (std::uint32_t i = 0; i < d->inputs(); ++i) acc += q[i] * std::int32_t(w[std::size_t(o) * d->inputs() + i]);
      const float combined = detail::combined_scale(d->weight()->scales()->Get(o), in_scale);
      next[o] = activate_f32(detail::dequantise(acc, combined, d->bias()->Get(o)), d->activation());
    }
    v = std::move(next);
  }
  for (std::size_t o = 0; o < v.size(); ++o) {
    const float scaled = v[o] * net->output_std()->Get(o);
    v[o] = scaled + net->output_mean()->Get(o);
  }
  return v;
}

// The network of `role` when `input` (and `outputs` values, unless outputs_given is false) fit it.
Status find_network(const Model& model, NetworkRole role, std::size_t inputs, bool outputs_given, std::size_t outputs,
                    const fb::Network** out) {
  if (Status loaded = detail::ModelAccess::check_loaded(model, "reference_evaluate"); !loaded) return loaded;
  const Model::Impl& m = detail::ModelAccess::impl(model);
  const fb::Network* net = m.network_by_role[static_cast<int>(role)];
  if (!net) return Status(ErrorCode::MissingData, m.name + ": has no " + network_role_name(role));
  const NetworkInfo* info = model.network(role);
  if (inputs != info->inputs() || (outputs_given && outputs != info->outputs()))
    return Status(ErrorCode::InvalidArgument, std::string(network_role_name(role)) + " takes " +
                                                  std::to_string(info->inputs()) + " inputs and gives " +
                                                  std::to_string(info->outputs()) + " outputs");
  *out = net;
  return Status::success();
}

}  // namespace

Status reference_evaluate(const Model& model, NetworkRole role, Span<const float> input, Span<float> output) {
  const fb::Network* net = nullptr;
  Status s = find_network(model, role, input.size(), true, output.size(), &net);
  if (!s) return s;
  LMM_TRY {
    if (model.network(role)->has_int8_layers()) {
      const std::vector<float> out = int8_network(net, input);
      std::copy(out.begin(), out.end(), output.begin());
    } else {
      const std::vector<double> out = float_network(net, input);
      for (std::size_t o = 0; o < out.size(); ++o) output[o] = static_cast<float>(out[o]);
    }
  }
  LMM_CATCH_BAD_ALLOC(return Status(ErrorCode::IoError, "out of memory in reference_evaluate");)
  return Status::success();
}

namespace detail {

Status reference_float_activations(const Model& model, NetworkRole role, Span<const float> input,
                                   std::vector<std::vector<double>>* layers) {
  const fb::Network* net = nullptr;
  Status s = find_network(model, role, input.size(), false, 0, &net);
  if (!s) return s;
  if (model.network(role)->has_int8_layers())
    return Status(ErrorCode::InvalidArgument, std::string(network_role_name(role)) + " has int8 layers");
  layers->clear();
  LMM_TRY { float_network(net, input, layers); }
  LMM_CATCH_BAD_ALLOC(return Status(ErrorCode::IoError, "out of memory in reference_float_activations");)
  return Status::success();
}

}  // namespace detail
}  // namespace lmm
