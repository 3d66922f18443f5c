// Repacking float networks into kernel panels (see kernels/packed.h), once at load. Input
// normalisation is folded into the first layer and output de-normalisation into the last
// (when it has no activation): both are affine maps next to an affine layer, so folding changes
// only rounding, which the tests bound against the unfolded reference.
#include <algorithm>

#include "format/model_impl.h"
#include "kernels/int8_rules.h"

namespace lmm::detail {

std::size_t PackedNetwork::bytes() const noexcept {
  std::size_t n = (output_mean.size() + output_std.size()) * sizeof(float);
  for (const PackedDense& l : layers) n += (l.weights.size() + l.bias.size()) * sizeof(float);
  for (const PackedDenseI8& l : layers_i8)
    n += l.weights.size() +
         (l.scale.size() + l.bias.size() + l.weight_sums.size() + l.output_std.size() + l.output_mean.size()) * 4;
  n += (input_mean.size() + input_std.size()) * sizeof(float);
  return n;
}

namespace {

// Packs float layer `d`; with `in_mean`/`in_std`, folds the input normalisation into it, and with
// `out_mean`/`out_std`, the output de-normalisation.
void pack_float_layer(const fb::Dense* d, PackedDense& p, bool skip_zero_inputs, std::uint32_t block_panels,
                      const float* in_mean, const float* in_std, const float* out_mean, const float* out_std) {
  p.inputs = d->inputs();
  p.outputs = d->outputs();
  p.outputs_padded = pad_to_panel(d->outputs());
  p.activation = static_cast<Activation>(d->activation());
  p.skip_zero_inputs = skip_zero_inputs;
  p.block_panels = block_panels;
  p.weights.assign(std::size_t(p.outputs_padded) * p.inputs, 0.0f);
  p.bias.assign(p.outputs_padded, 0.0f);
  const float* w = d->weight()->f32()->data();
  for (std::uint32_t o = 0; o < p.outputs; ++o) {
    const double scale = out_std ? out_std[o] : 1.0;
    double bias = d->bias()->Get(o);
    const std::uint32_t b = o / (block_panels * kPanel);
    const std::uint32_t width = p.block_width(b);
    float* column =
        p.weights.data() + std::size_t(b) * block_panels * kPanel * p.inputs + (o - b * block_panels * kPanel);
    for (std::uint32_t i = 0; i < p.inputs; ++i) {
      double wi = w[std::size_t(o) * p.inputs + i];
      if (in_std) {
        // W ((v - mean) / std) = (W / std) v - W mean / std
        wi /= in_std[i];
        bias -= wi * in_mean[i];
      }
      column[std::size_t(i) * width] = static_cast<float>(wi * scale);
    }
    p.bias[o] = static_cast<float>(out_std ? bias * scale + out_mean[o] : bias);
  }
}

bool after_relu(const fb::Network* net, flatbuffers::uoffset_t l) {
  return l > 0 && static_cast<Activation>(net->layers()->Get(l - 1)->activation()) == Activation::ReLU;
}

void pack_float_network(const fb::Network* net, PackedNetwork* out, bool skip_zero_inputs, std::uint32_t block_panels) {
  const flatbuffers::uoffset_t count = net->layers()->size();
  out->role = static_cast<NetworkRole>(net->role());
  out->inputs = net->layers()->Get(0)->inputs();
  out->outputs = net->layers()->Get(count - 1)->outputs();
  const float* in_mean = net->input_mean()->data();
  const float* in_std = net->input_std()->data();
  const float* out_mean = net->output_mean()->data();
  const float* out_std = net->output_std()->data();
  const bool fold_output = static_cast<Activation>(net->layers()->Get(count - 1)->activation()) == Activation::None;

  out->layers.resize(count);
  for (flatbuffers::uoffset_t l = 0; l < count; ++l) {
    const bool first = l == 0, last = l + 1 == count;
    pack_float_layer(net->layers()->Get(l), out->layers[l], skip_zero_inputs && after_relu(net, l), block_panels,
                     first ? in_mean : nullptr, first ? in_std : nullptr, last && fold_output ? out_mean : nullptr,
                     last && fold_output ? out_std : nullptr);
    out->steps.push_back(PackedStep{true, static_cast<std::uint32_t>(l)});
    out->max_width_padded = std::max(out->max_width_padded, out->layers[l].outputs_padded);
  }
  if (!fold_output) {
    out->output_mean.assign(out_mean, out_mean + out->outputs);
    out->output_std.assign(out_std, out_std + out->outputs);
  }
  out->max_width_padded = std::max(out->max_width_padded, pad_to_panel(out->inputs));
}

void pack_int8_layer(const fb::Dense* d, PackedDenseI8& p, std::uint32_t block_panels) {
  const fb::ActivationQuant* q = d->input_quant();
  p.inputs = d->inputs();
  p.inputs_padded = (d->inputs() + kInt8Group - 1) / kInt8Group * kInt8Group;
  p.outputs = d->outputs();
  p.outputs_padded = pad_to_panel(d->outputs());
  p.activation = static_cast<Activation>(d->activation());
  p.input_scale = q->scale();
  p.inverse_input_scale = inverse_scale(q->scale());
  p.qmin = q->qmin();
  p.qmax = q->qmax();
  p.block_panels = block_panels;
  p.weights.assign(std::size_t(p.outputs_padded) * p.inputs_padded, 0);
  p.scale.assign(p.outputs_padded, 0.0f);
  p.bias.assign(p.outputs_padded, 0.0f);
  p.weight_sums.assign(p.outputs_padded, 0);
  const std::int8_t* w = d->weight()->i8()->data();
  for (std::uint32_t o = 0; o < p.outputs; ++o) {
    const std::uint32_t b = o / (block_panels * kPanel);
    const std::uint32_t width = p.block_width(b);
    const std::uint32_t k = o - b * block_panels * kPanel;
    std::int8_t* block = p.weights.data() + std::size_t(b) * block_panels * kPanel * p.inputs_padded;
    std::int32_t sum = 0;
    for (std::uint32_t i = 0; i < p.inputs; ++i) {
      const std::int8_t v = w[std::size_t(o) * p.inputs + i];
      block[(std::size_t(i / kInt8Group) * width + k) * kInt8Group + i % kInt8Group] = v;
      sum += v;
    }
    p.weight_sums[o] = sum;
    p.scale[o] = combined_scale(d->weight()->scales()->Get(o), q->scale());
    p.bias[o] = d->bias()->Get(o);
  }
}

// A network with int8 layers, maybe some float32 ones among them: nothing is folded, the kernels
// follow the format's arithmetic from the normalised input.
void pack_int8_network(const fb::Network* net, PackedNetwork* out, bool skip_zero_inputs, std::uint32_t block_panels,
                       std::uint32_t block_panels_i8) {
  const flatbuffers::uoffset_t count = net->layers()->size();
  out->role = static_cast<NetworkRole>(net->role());
  out->inputs = net->layers()->Get(0)->inputs();
  out->outputs = net->layers()->Get(count - 1)->outputs();
  out->input_mean.assign(net->input_mean()->begin(), net->input_mean()->end());
  out->input_std.assign(net->input_std()->begin(), net->input_std()->end());
  out->output_mean.assign(net->output_mean()->begin(), net->output_mean()->end());
  out->output_std.assign(net->output_std()->begin(), net->output_std()->end());
  for (flatbuffers::uoffset_t l = 0; l < count; ++l) {
    const fb::Dense* d = net->layers()->Get(l);
    PackedStep step;
    step.is_float = d->weight()->dtype() == fb::DType_F32;
    if (step.is_float) {
      step.index = static_cast<std::uint32_t>(out->layers.size());
      out->layers.emplace_back();
      pack_float_layer(d, out->layers.back(), skip_zero_inputs && after_relu(net, l), block_panels, nullptr, nullptr,
                       nullptr, nullptr);
    } else {
      step.index = static_cast<std::uint32_t>(out->layers_i8.size());
      out->layers_i8.emplace_back();
      pack_int8_layer(d, out->layers_i8.back(), block_panels_i8);
    }
    out->steps.push_back(step);
    out->max_width_padded = std::max({out->max_width_padded, pad_to_panel(d->outputs()), pad_to_panel(d->inputs())});
  }
  // The output de-normalisation in the last layer's epilogue, vectorised there, when that layer is
  // int8 and its activation is not ELU (the epilogue takes ELU's exp scalar, after its store).
  if (!out->steps.back().is_float && !out->output_std.empty()) {
    PackedDenseI8& last = out->layers_i8[out->steps.back().index];
    if (last.activation != Activation::ELU) {
      last.output_std.assign(last.outputs_padded, 0.0f);
      last.output_mean.assign(last.outputs_padded, 0.0f);
      std::copy(out->output_std.begin(), out->output_std.end(), last.output_std.begin());
      std::copy(out->output_mean.begin(), out->output_mean.end(), last.output_mean.begin());
      out->output_std.clear();
      out->output_mean.clear();
    }
  }
}

}  // namespace

Status pack_networks(Model::Impl& m, const LoadOptions& options) {
  for (int role = 0; role < kNetworkRoleCount; ++role) {
    const fb::Network* net = m.network_by_role[role];
    if (!net) continue;
    auto packed = std::make_unique<PackedNetwork>();
    bool any_int8 = false;
    for (const fb::Dense* d : *net->layers()) any_int8 = any_int8 || d->weight()->dtype() == fb::DType_I8;
    if (any_int8) {
      pack_int8_network(net, packed.get(), options.skip_zero_inputs, m.kernels->block_panels,
                        m.kernels->block_panels_i8);
    } else {
      pack_float_network(net, packed.get(), options.skip_zero_inputs, m.kernels->block_panels);
    }
    m.packed[role] = std::move(packed);
  }
  return Status::success();
}

}  // namespace lmm::detail
