// Repacking float networks into kernel panels (see kernels/packed.h), once at load. Input
// normalisation is folded into the first layer and output de-normalisation into the last
// (when it has no activation): both are affine maps next to an affine layer, so folding changes
// only rounding, which the tests bound against the unfolded reference.
#include <algorithm>

#include "format/model_impl.h"

namespace lmm::detail {

std::size_t PackedNetwork::bytes() const noexcept {
  std::size_t n = (output_mean.size() + output_std.size()) * sizeof(float);
  for (const PackedDense& l : layers) n += (l.weights.size() + l.bias.size()) * sizeof(float);
  return n;
}

namespace {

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
    const fb::Dense* d = net->layers()->Get(l);
    PackedDense& p = out->layers[l];
    p.inputs = d->inputs();
    p.outputs = d->outputs();
    p.outputs_padded = pad_to_panel(d->outputs());
    p.activation = static_cast<Activation>(d->activation());
    p.skip_zero_inputs =
        skip_zero_inputs && l > 0 && static_cast<Activation>(net->layers()->Get(l - 1)->activation()) == Activation::ReLU;
    p.block_panels = block_panels;
    p.weights.assign(std::size_t(p.outputs_padded) * p.inputs, 0.0f);
    p.bias.assign(p.outputs_padded, 0.0f);
    const float* w = d->weight()->f32()->data();
    const bool first = l == 0, last = l + 1 == count;
    for (std::uint32_t o = 0; o < p.outputs; ++o) {
      const double scale = (last && fold_output) ? out_std[o] : 1.0;
      double bias = d->bias()->Get(o);
      const std::uint32_t b = o / (block_panels * kPanel);
      const std::uint32_t width = p.block_width(b);
      float* column = p.weights.data() + std::size_t(b) * block_panels * kPanel * p.inputs + (o - b * block_panels * kPanel);
      for (std::uint32_t i = 0; i < p.inputs; ++i) {
        double wi = w[std::size_t(o) * p.inputs + i];
        if (first) {
          // W ((v - mean) / std) = (W / std) v - W mean / std
          wi /= in_std[i];
          bias -= wi * in_mean[i];
        }
        column[std::size_t(i) * width] = static_cast<float>(wi * scale);
      }
      p.bias[o] = static_cast<float>((last && fold_output) ? bias * scale + out_mean[o] : bias);
    }
    out->max_width_padded = std::max(out->max_width_padded, p.outputs_padded);
  }
  if (!fold_output) {
    out->output_mean.assign(out_mean, out_mean + out->outputs);
    out->output_std.assign(out_std, out_std + out->outputs);
  }
  out->max_width_padded = std::max(out->max_width_padded, pad_to_panel(out->inputs));
}

}  // namespace

Status pack_networks(Model::Impl& m, const LoadOptions& options) {
  for (int role = 0; role < 4; ++role) {
    const fb::Network* net = m.network_by_role[role];
    if (!net) continue;
    bool all_float = true;
    for (const fb::Dense* d : *net->layers()) all_float = all_float && d->weight()->dtype() == fb::DType_F32;
    if (!all_float) continue;  // int8 networks are evaluated by the int8 kernels
    auto packed = std::make_unique<PackedNetwork>();
    pack_float_network(net, packed.get(), options.skip_zero_inputs, m.kernels->block_panels);
    m.packed[role] = std::move(packed);
  }
  return Status::success();
}

}  // namespace lmm::detail
