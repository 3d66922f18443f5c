// The micro runtime's calls: networks straight from the file's row-major weights (no repacking,
// so nothing to allocate), in a caller's workspace. The int8 arithmetic is the format's
// (kernels/int8_rules.h), step for step as the reference evaluator (format/reference.cpp) does
// it; only the integer dot products differ by kernel (micro/micro_impl.h), and those are exact.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "format/fb_tensor.h"
#include "kernels/int8_rules.h"
#include "lmm/micro.h"
#include "lmm_generated.h"
#include "micro/micro_impl.h"

namespace lmm::micro {
namespace {

Error fail(ErrorCode code, const char* message, int network = -1) noexcept { return Error{code, message, network, -1}; }

const fb::Model* root_of(const Model& m) noexcept { return static_cast<const fb::Model*>(m.root); }

const fb::Network* network_of(const Model& m, NetworkRole role) noexcept {
  if (!m.root || !m.has(role)) return nullptr;
  for (const fb::Network* net : *root_of(m)->networks())
    if (net->role() == static_cast<fb::Role>(role)) return net;
  return nullptr;
}

// The widest vector between layers (the input included).
std::size_t widest(const fb::Network* net) noexcept {
  std::size_t w = net->layers()->Get(0)->inputs();
  for (const fb::Dense* d : *net->layers()) w = std::max<std::size_t>(w, d->outputs());
  return w;
}

// The workspace of a network of width w: a staged input, two activation buffers, and the 16-bit
// quantised inputs (in floats, rounded up).
std::size_t floats_for(std::size_t w) noexcept { return 3 * w + (impl::padded_inputs(w) + 1) / 2; }

float activate(float v, fb::Activation a) noexcept {
  switch (a) {
    case fb::Activation_ReLU: return v > 0.0f ? v : 0.0f;
    case fb::Activation_ELU: return lmm::detail::elu(v);
    default: return v;
  }
}

bool all_finite(const float* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// A float32 layer: bias plus the products in input order, in float32.
void dense_f32(const fb::Dense* d, const float* in, float* out) noexcept {
  const float* w = d->weight()->f32()->data();
  const float* bias = d->bias()->data();
  const std::uint32_t inputs = d->inputs();
  for (std::uint32_t o = 0; o < d->outputs(); ++o) {
    const float* row = w + std::size_t(o) * inputs;
    float acc = bias[o];
    for (std::uint32_t i = 0; i < inputs; ++i) {
      const float product = row[i] * in[i];
      acc += product;
    }
    out[o] = activate(acc, d->activation());
  }
}

// An int8 layer: quantise the inputs once, integer dot products, then float(acc) * (s_w * s_in) + b.
void dense_i8(const fb::Dense* d, const float* in, float* out, std::int16_t* q, Kernel kernel) noexcept {
  const fb::ActivationQuant* quant = d->input_quant();
  const float in_scale = quant->scale();
  const float inverse = lmm::detail::inverse_scale(in_scale);
  const std::uint32_t inputs = d->inputs(), outputs = d->outputs();
  const bool dsp = kernel == Kernel::Dsp;
  for (std::size_t i = inputs; i < impl::padded_inputs(inputs); ++i) q[dsp ? impl::interleaved_index(i) : i] = 0;
  for (std::uint32_t i = 0; i < inputs; ++i) {
    const float v = lmm::detail::quantise(in[i], inverse, quant->qmin(), quant->qmax());
    q[dsp ? impl::interleaved_index(i) : i] = static_cast<std::int16_t>(v);
  }
  const std::int8_t* w = d->weight()->i8()->data();
  const float* scales = d->weight()->scales()->data();
  const float* bias = d->bias()->data();
  auto finish = [&](std::uint32_t o, std::int32_t acc) {
    const float combined = lmm::detail::combined_scale(scales[o], in_scale);
    out[o] = activate(lmm::detail::dequantise(acc, combined, bias[o]), d->activation());
  };
  std::uint32_t o = 0;
  if (dsp) {
    for (; o + 2 <= outputs; o += 2) {
      std::int32_t acc[2];
      impl::dot2_dsp(w + std::size_t(o) * inputs, w + std::size_t(o + 1) * inputs, q, inputs, acc);
      finish(o, acc[0]);
      finish(o + 1, acc[1]);
    }
    if (o < outputs) {  // an odd last row: paired with itself
      std::int32_t acc[2];
      impl::dot2_dsp(w + std::size_t(o) * inputs, w + std::size_t(o) * inputs, q, inputs, acc);
      finish(o, acc[0]);
    }
    return;
  }
  for (; o < outputs; ++o) finish(o, impl::dot_scalar(w + std::size_t(o) * inputs, q, inputs));
}

// The network on an input given in two parts (x and z; `second` may be empty), into output.
Error run(const Model& model, NetworkRole role, Span<const float> first, Span<const float> second, Span<float> output,
          Span<float> workspace) noexcept {
  const int r = static_cast<int>(role);
  const fb::Network* net = network_of(model, role);
  if (!net) return fail(ErrorCode::MissingData, "the model has no such network", r);
  const std::size_t inputs = net->input_mean()->size(), outputs = net->output_mean()->size();
  if (first.size() + second.size() != inputs) return fail(ErrorCode::InvalidArgument, "wrong number of inputs", r);
  if (output.size() != outputs) return fail(ErrorCode::InvalidArgument, "wrong number of outputs", r);
  if (!all_finite(first.data(), first.size()) || !all_finite(second.data(), second.size()))
    return fail(ErrorCode::InvalidArgument, "an input is NaN or infinite", r);
  const std::size_t w = widest(net);
  if (workspace.size() < floats_for(w) || !workspace.data())
    return fail(ErrorCode::WorkspaceTooSmall, "the workspace is smaller than workspace_floats()", r);
  float* a = workspace.data() + w;
  float* b = a + w;
  auto* q = reinterpret_cast<std::int16_t*>(b + w);
  // (v - mean) / std, in float32.
  const float* mean = net->input_mean()->data();
  const float* stdev = net->input_std()->data();
  for (std::size_t i = 0; i < inputs; ++i) {
    const float v = i < first.size() ? first[i] : second[i - first.size()];
    a[i] = (v - mean[i]) / stdev[i];
  }
  for (const fb::Dense* d : *net->layers()) {
    if (d->weight()->dtype() == fb::DType_I8)
      dense_i8(d, a, b, q, model.kernel);
    else
      dense_f32(d, a, b);
    std::swap(a, b);
  }
  const float* out_mean = net->output_mean()->data();
  const float* out_std = net->output_std()->data();
  for (std::size_t o = 0; o < outputs; ++o) output[o] = lmm::detail::denormalise(a[o], out_std[o], out_mean[o]);
  if (!all_finite(output.data(), outputs))
    return fail(ErrorCode::NonFinite, "a result overflowed: the input is far outside the training data", r);
  return Error{};
}

}  // namespace

NetworkShape network_shape(const Model& model, NetworkRole role) noexcept {
  const fb::Network* net = network_of(model, role);
  if (!net) return NetworkShape{};
  return NetworkShape{net->input_mean()->size(), net->output_mean()->size()};
}

std::size_t workspace_floats(const Model& model, NetworkRole role) noexcept {
  const fb::Network* net = network_of(model, role);
  return net ? floats_for(widest(net)) : 0;
}

std::size_t workspace_floats(const Model& model) noexcept {
  std::size_t n = 0;
  for (int r = 0; r < kNetworkRoleCount; ++r) n = std::max(n, workspace_floats(model, static_cast<NetworkRole>(r)));
  return n;
}

Error evaluate(const Model& model, NetworkRole role, Span<const float> input, Span<float> output,
               Span<float> workspace) noexcept {
  return run(model, role, input, Span<const float>(), output, workspace);
}

Error decompress(const Model& model, Span<const float> x, Span<const float> z, Span<float> y,
                 Span<float> workspace) noexcept {
  const int r = static_cast<int>(NetworkRole::Decompressor);
  if (x.size() != model.feature_size) return fail(ErrorCode::InvalidArgument, "x is not feature_size values", r);
  if (z.size() != model.latent_size) return fail(ErrorCode::InvalidArgument, "z is not latent_size values", r);
  return run(model, NetworkRole::Decompressor, x, z, y, workspace);
}

Error decompress_frame(const Model& model, std::uint32_t frame, Span<float> y, Span<float> workspace) noexcept {
  const int r = static_cast<int>(NetworkRole::Decompressor);
  const fb::Database* db = model.root ? root_of(model)->database() : nullptr;
  if (!db || !db->x() || !(db->z() || db->z_keys()))
    return fail(ErrorCode::MissingData, "the database has no features x or latents z", r);
  if (db->z_keys() || db->y_corrections())
    return fail(ErrorCode::Unsupported, "latents at key frames and pose corrections need the full runtime", r);
  if (frame >= model.frames) return fail(ErrorCode::OutOfRange, "frame is past the database", r);
  const fb::Network* net = network_of(model, NetworkRole::Decompressor);
  if (!net) return fail(ErrorCode::MissingData, "the model has no decompressor", r);
  // x and z are staged at the workspace's start, the part the network's run leaves to its input.
  const std::size_t w = widest(net);
  if (workspace.size() < floats_for(w) || !workspace.data())
    return fail(ErrorCode::WorkspaceTooSmall, "the workspace is smaller than workspace_floats()", r);
  float* x = workspace.data();
  float* z = x + model.feature_size;
  lmm::detail::read_row(lmm::detail::tensor_view(db->x()), frame, x);
  lmm::detail::read_row(lmm::detail::tensor_view(db->z()), frame, z);
  return run(model, NetworkRole::Decompressor, Span<const float>(x, model.feature_size),
             Span<const float>(z, model.latent_size), y, workspace);
}

Error decode_pose(const Model& model, Span<const float> y, Span<Transform> joints) noexcept {
  if (!model.root) return fail(ErrorCode::MissingData, "decode_pose: the model is empty");
  if (model.pose_positions < 0 || model.pose_rotations < 0)
    return fail(ErrorCode::MissingData, "decode_pose: the y layout has no local_position or local_rotation_xform_xy");
  if (y.size() != model.pose_size) return fail(ErrorCode::InvalidArgument, "decode_pose: y is not pose_size values");
  if (joints.size() != model.joint_count)
    return fail(ErrorCode::InvalidArgument, "decode_pose: joints is not joint_count transforms");
  if (!all_finite(y.data(), y.size())) return fail(ErrorCode::InvalidArgument, "decode_pose: y holds a NaN or inf");
  const auto* parents = root_of(model)->skeleton()->parents();
  joints[0] = Transform{};
  for (std::uint32_t j = 1; j < model.joint_count; ++j) {
    const std::size_t stored = j - 1;  // joint 0 is not stored
    const float* p = y.data() + static_cast<std::size_t>(model.pose_positions) + 3 * stored;
    const Quat local = quat_from_xform_xy(y.data() + static_cast<std::size_t>(model.pose_rotations) + 6 * stored);
    const Transform& parent = joints[static_cast<std::size_t>(parents->Get(j))];
    compose_transform(parent.rotation, parent.position, local, Vec3{p[0], p[1], p[2]}, &joints[j].rotation,
                      &joints[j].position);
  }
  return Error{};
}

}  // namespace lmm::micro
