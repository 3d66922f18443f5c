// Semantic validation of a verified model: everything the FlatBuffers verifier cannot know.
// Every failure names the part of the file that is wrong and what was expected.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "format/bounds.h"
#include "format/fb_tensor.h"
#include "format/model_impl.h"
#include "format/validate_util.h"
#include "kernels/int8_rules.h"
#include "lmm_layouts.h"
#include "util/half.h"

namespace lmm::detail {

// The public enums say what the schema says, value for value.
static_assert(static_cast<int>(fb::Role_MAX) + 1 == kNetworkRoleCount, "NetworkRole and the schema's Role differ");
static_assert(static_cast<int>(NetworkRole::Projector) == static_cast<int>(fb::Role_Projector));
namespace {

std::string role_label(fb::Role role) {
  switch (role) {
    case fb::Role_Compressor: return "compressor";
    case fb::Role_Decompressor: return "decompressor";
    case fb::Role_Stepper: return "stepper";
    case fb::Role_Projector: return "projector";
  }
  return "network";
}

Status check_finite_vector(const flatbuffers::Vector<float>* v, const std::string& what) {
  if (!v) return Status::success();
  const std::int64_t bad = first_non_finite(v->data(), v->size());
  if (bad >= 0)
    return invalid(what, ": value ", bad, " is ", v->Get(static_cast<flatbuffers::uoffset_t>(bad)),
                   ", expected a finite number");
  return Status::success();
}

// Means and offsets: finite and within kMaxOffset.
Status check_bounded_vector(const flatbuffers::Vector<float>* v, const std::string& what) {
  if (!v) return Status::success();
  const std::int64_t bad = first_out_of_bounds(v->data(), v->size());
  if (bad >= 0)
    return invalid(what, ": value ", bad, " is ", v->Get(static_cast<flatbuffers::uoffset_t>(bad)),
                   ", expected a finite number within +-", kMaxOffset);
  return Status::success();
}

Status check_scales(const fb::Tensor* t, std::uint64_t expected, const std::string& what) {
  if (length(t->scales()) != expected)
    return invalid(what, ": has ", length(t->scales()), " scales, expected ", expected);
  for (std::uint64_t i = 0; i < expected; ++i) {
    const float s = t->scales()->Get(static_cast<flatbuffers::uoffset_t>(i));
    if (!scale_in_bounds(s)) return invalid(what, ": scale ", i, " is ", s, ", expected ", ScaleRange{});
  }
  if (t->offsets() && length(t->offsets()) != expected)
    return invalid(what, ": has ", length(t->offsets()), " offsets, expected ", expected);
  return check_bounded_vector(t->offsets(), what + " offsets");
}

std::uint64_t expected_values(fb::DType dtype, std::uint64_t rows, std::uint64_t cols) noexcept {
  return dtype == fb::DType_I4 ? rows * ((cols + 1) / 2) : rows * cols;
}

std::size_t tensor_bytes(const fb::Tensor* t) noexcept {
  std::size_t bytes = 0;
  switch (t->dtype()) {
    case fb::DType_F32: bytes = length(t->f32()) * 4; break;
    case fb::DType_F16: bytes = length(t->f16()) * 2; break;
    case fb::DType_I8:
    case fb::DType_I4: bytes = length(t->i8()); break;
  }
  return bytes + (length(t->scales()) + length(t->offsets())) * 4;
}

// A tensor's shape, stored length, dtype-specific data and finiteness.
Status check_tensor(const fb::Tensor* t, const std::string& what, std::uint64_t rows, std::uint64_t cols,
                    bool is_weight) {
  if (t->dtype() < fb::DType_MIN || t->dtype() > fb::DType_MAX)
    return invalid(what, ": unknown dtype ", int(t->dtype()));
  if (is_weight && t->dtype() != fb::DType_F32 && t->dtype() != fb::DType_I8)
    return invalid(what, ": dtype ", fb::EnumNameDType(t->dtype()), " is not supported for weights (F32 or I8)");
  if (t->rows() != rows || t->cols() != cols)
    return invalid(what, ": shape is ", t->rows(), " x ", t->cols(), ", expected ", rows, " x ", cols);
  const std::uint64_t expected = expected_values(t->dtype(), rows, cols);
  if (stored_values(t) != expected) return invalid(what, " have ", stored_values(t), " values, expected ", expected);
  switch (t->dtype()) {
    case fb::DType_F32: return check_finite_vector(t->f32(), what);
    case fb::DType_F16:
      for (std::uint64_t i = 0; i < expected; ++i)
        if (!half_is_finite(t->f16()->Get(static_cast<flatbuffers::uoffset_t>(i))))
          return invalid(what, ": value ", i, " is not finite");
      if (t->scales() || t->offsets()) return invalid(what, ": float16 data takes no scales or offsets");
      return Status::success();
    case fb::DType_I8:
    case fb::DType_I4: {
      const bool per_row = t->scale_axis() == fb::ScaleAxis_Row;
      if (is_weight && !per_row) return invalid(what, ": weight scales must be per output row");
      if (is_weight && t->offsets()) return invalid(what, ": weights are symmetric and take no offsets");
      // An unknown axis is a corrupt file, not a column (the micro loader refuses it too).
      if (!is_weight && t->scale_axis() != fb::ScaleAxis_Column)
        return invalid(what, ": database scales must be per column (scale_axis is ", int(t->scale_axis()), ")");
      if (is_weight) {
        for (std::uint64_t i = 0; i < expected; ++i)
          if (t->i8()->Get(static_cast<flatbuffers::uoffset_t>(i)) < -kInt8Max)
            return invalid(what, ": value ", i, " is ", -kInt8Max - 1, "; int8 weights are symmetric, in [", -kInt8Max,
                           ", ", kInt8Max, "]");
      }
      return check_scales(t, per_row ? rows : cols, what);
    }
  }
  return Status::success();
}

Status check_layout(const fb::Layout* layout, const char* what, Layout* out) {
  if (!layout) return invalid(what, ": missing");
  if (layout->size() == 0) return invalid(what, ": size is 0");
  if (layout->size() > kMaxVectorSize) return invalid(what, ": size ", layout->size(), " is above ", kMaxVectorSize);
  if (length(layout->segments()) > kMaxSegments)
    return invalid(what, ": has ", length(layout->segments()), " segments, at most ", kMaxSegments);
  out->size = layout->size();
  if (layout->segments()) {
    for (flatbuffers::uoffset_t i = 0; i < layout->segments()->size(); ++i) {
      const fb::Segment* s = layout->segments()->Get(i);
      if (!s->name() || s->name()->size() == 0) return invalid(what, ": segment ", i, " has no name");
      if (std::uint64_t(s->offset()) + s->size() > layout->size())
        return invalid(what, ": segment '", s->name()->str(), "' spans [", s->offset(), ", ",
                       std::uint64_t(s->offset()) + s->size(), ") beyond the size ", layout->size());
      if (out->find(s->name()->str())) return invalid(what, ": segment '", s->name()->str(), "' appears twice");
      out->segments.push_back(Segment{s->name()->str(), s->offset(), s->size()});
    }
  }
  return Status::success();
}

Status check_skeleton(const fb::Skeleton* s, Skeleton* out) {
  if (!s) return invalid("skeleton: missing");
  const std::uint64_t joints = length(s->parents());
  if (joints == 0) return invalid("skeleton: has no joints");
  if (joints > kMaxJoints) return invalid("skeleton: has ", joints, " joints, at most ", kMaxJoints);
  if (length(s->names()) != joints)
    return invalid("skeleton: has ", length(s->names()), " names for ", joints, " joints");
  if (length(s->offsets()) != joints * 3)
    return invalid("skeleton: has ", length(s->offsets()), " offset values, expected ", joints * 3);
  for (flatbuffers::uoffset_t j = 0; j < joints; ++j) {
    const flatbuffers::String* name = s->names()->Get(j);
    out->names.push_back(name ? name->str() : std::string());
    const int parent = s->parents()->Get(j);
    if (j == 0 && parent != -1) return invalid("skeleton: the root joint has parent ", parent, ", expected -1");
    if (j > 0 && (parent < 0 || parent >= static_cast<int>(j)))
      return invalid("skeleton: joint ", j, " (", out->names.back(), ") has parent ", parent,
                     ": parents must be earlier joints, so that they form one tree");
    out->parents.push_back(parent);
  }
  Status st = check_finite_vector(s->offsets(), "skeleton offsets");
  if (!st) return st;
  out->offsets.assign(s->offsets()->begin(), s->offsets()->end());
  if (!(s->fps() >= kMinFps && s->fps() <= kMaxFps))
    return invalid("skeleton: fps is ", s->fps(), ", expected ", kMinFps, " to ", kMaxFps);
  if (!(std::isfinite(s->source_fps()) && s->source_fps() >= 0.0f))
    return invalid("skeleton: source_fps is ", s->source_fps());
  out->fps = s->fps();
  out->source_fps = s->source_fps();
  const std::pair<const char*, int> roles[] = {{"hips", s->hips()},
                                               {"left_foot", s->left_foot()},
                                               {"right_foot", s->right_foot()},
                                               {"left_toe", s->left_toe()},
                                               {"right_toe", s->right_toe()}};
  for (const auto& [label, index] : roles)
    if (index < -1 || index >= static_cast<int>(joints))
      return invalid("skeleton: ", label, " joint index ", index, " is not one of the ", joints, " joints");
  out->hips = s->hips();
  out->left_foot = s->left_foot();
  out->right_foot = s->right_foot();
  out->left_toe = s->left_toe();
  out->right_toe = s->right_toe();
  return Status::success();
}

// An input std divides, so it must be positive; an output std of 0 multiplies and means "always
// the mean" (the reference's scale for constant outputs such as bone offsets).
Status check_normalisation(const flatbuffers::Vector<float>* mean, const flatbuffers::Vector<float>* stdev,
                           std::uint64_t n, const std::string& what, bool zero_allowed) {
  if (length(mean) != n) return invalid(what, " mean has ", length(mean), " values, expected ", n);
  if (length(stdev) != n) return invalid(what, " std has ", length(stdev), " values, expected ", n);
  Status st = check_bounded_vector(mean, what + " mean");
  if (!st) return st;
  for (flatbuffers::uoffset_t i = 0; i < n; ++i) {
    const float s = stdev->Get(i);
    if (!(scale_in_bounds(s) || (zero_allowed && s == 0.0f)))
      return invalid(what, " std ", i, " is ", s, ", expected ", zero_allowed ? "0 or " : "", ScaleRange{});
  }
  return Status::success();
}

Status check_network(const fb::Network* net, NetworkInfo* info) {
  if (net->role() < fb::Role_MIN || net->role() > fb::Role_MAX)
    return invalid("network with unknown role ", int(net->role()));
  const std::string name = role_label(net->role());
  info->role = static_cast<NetworkRole>(net->role());
  if (length(net->layers()) == 0) return invalid(name, ": has no layers");
  if (length(net->layers()) > kMaxLayers)
    return invalid(name, ": has ", length(net->layers()), " layers, at most ", kMaxLayers);
  for (flatbuffers::uoffset_t l = 0; l < net->layers()->size(); ++l) {
    const fb::Dense* d = net->layers()->Get(l);
    const std::string what = name + " layer " + std::to_string(l + 1);
    if (d->inputs() == 0 || d->outputs() == 0)
      return invalid(what, ": has ", d->inputs(), " inputs and ", d->outputs(), " outputs");
    if (d->inputs() > kMaxVectorSize || d->outputs() > kMaxVectorSize)
      return invalid(what, ": has ", d->inputs(), " inputs and ", d->outputs(), " outputs, at most ", kMaxVectorSize,
                     " each");
    if (l > 0 && d->inputs() != info->layers.back().outputs)
      return invalid(what, ": takes ", d->inputs(), " inputs but layer ", l, " gives ", info->layers.back().outputs);
    if (d->activation() < fb::Activation_MIN || d->activation() > fb::Activation_MAX)
      return invalid(what, ": unknown activation ", int(d->activation()));
    if (!d->weight()) return invalid(what, ": has no weights");
    Status st = check_tensor(d->weight(), what + ": weights", d->outputs(), d->inputs(), true);
    if (!st) return st;
    if (length(d->bias()) != d->outputs())
      return invalid(what, ": bias has ", length(d->bias()), " values, expected ", d->outputs());
    st = check_finite_vector(d->bias(), what + ": bias");
    if (!st) return st;
    LayerInfo layer;
    layer.inputs = d->inputs();
    layer.outputs = d->outputs();
    layer.activation = static_cast<Activation>(d->activation());
    layer.dtype = to_dtype(d->weight()->dtype());
    layer.parameter_bytes = tensor_bytes(d->weight()) + length(d->bias()) * 4;
    if (const fb::ActivationQuant* q = d->input_quant()) {
      if (!scale_in_bounds(q->scale()))
        return invalid(what, ": input activation scale is ", q->scale(), ", expected ", ScaleRange{});
      // Every kernel path takes |q| <= kInt8Max (the maddubs paths multiply |q| by sign-adjusted
      // weights, which must not overflow a signed byte).
      if (q->qmin() < -kInt8Max || q->qmax() > kInt8Max || q->qmin() >= q->qmax())
        return invalid(what, ": input activation range [", q->qmin(), ", ", q->qmax(), "] is not inside [", -kInt8Max,
                       ", ", kInt8Max, "]");
      layer.quantised_input = true;
      layer.input_scale = q->scale();
      layer.input_qmin = q->qmin();
      layer.input_qmax = q->qmax();
    } else if (layer.dtype == DType::I8) {
      return invalid(what, ": int8 weights need an input activation scale (input_quant)");
    }
    // A float32 layer may sit among int8 ones, but it takes float activations: a scale there
    // would mean an arithmetic no kernel implements.
    if (layer.dtype == DType::F32 && layer.quantised_input)
      return invalid(what, ": float32 weights take no input activation scale (input_quant)");
    info->parameter_bytes += layer.parameter_bytes;
    info->layers.push_back(layer);
  }
  Status st = check_normalisation(net->input_mean(), net->input_std(), info->inputs(), name + " input", false);
  if (!st) return st;
  st = check_normalisation(net->output_mean(), net->output_std(), info->outputs(), name + " output", true);
  if (!st) return st;
  info->parameter_bytes +=
      (length(net->input_mean()) + length(net->input_std()) + length(net->output_mean()) + length(net->output_std())) *
      4;
  return Status::success();
}

Status check_network_sizes(const NetworkInfo& net, std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  const std::string name = network_role_name(net.role);
  // 64-bit sums: x + z never wraps (the sizes are bounded too, kMaxVectorSize).
  auto expect = [&](const char* side, std::uint64_t actual, std::uint64_t expected, const char* why) {
    if (actual == expected) return Status::success();
    return invalid(name, ": has ", actual, " ", side, ", expected ", expected, " (", why, ")");
  };
  Status st;
  switch (net.role) {
    case NetworkRole::Decompressor:
      if (!(st = expect("inputs", net.inputs(), x + z, "features + latent"))) return st;
      return expect("outputs", net.outputs(), y, "pose vector");
    case NetworkRole::Compressor:
      if (net.inputs() < y)
        return invalid(name, ": has ", net.inputs(), " inputs, expected at least the pose vector's ", y);
      return expect("outputs", net.outputs(), z, "latent");
    case NetworkRole::Stepper:
      if (!(st = expect("inputs", net.inputs(), x + z, "features + latent"))) return st;
      return expect("outputs", net.outputs(), x + z, "features + latent");
    case NetworkRole::Projector:
      if (!(st = expect("inputs", net.inputs(), x, "features"))) return st;
      return expect("outputs", net.outputs(), x + z, "features + latent");
  }
  return Status::success();
}

Status check_database_tensor(const fb::Tensor* t, const char* what, std::uint32_t frames, std::uint32_t cols,
                             TensorInfo* info, TensorView* view) {
  if (!t) return Status::success();
  if (cols == 0) return invalid(what, ": present, but its size in the model is 0");
  Status st = check_tensor(t, what, frames, cols, false);
  if (!st) return st;
  info->present = true;
  info->dtype = to_dtype(t->dtype());
  info->rows = t->rows();
  info->cols = t->cols();
  info->bytes = tensor_bytes(t);
  *view = tensor_view(t);
  return Status::success();
}

Status check_database(Model::Impl& m) {
  const fb::Database* db = m.root->database();
  if (!db) return Status::success();
  DatabaseInfo& info = m.database;
  info.present = true;
  info.frames = db->frames();
  if (db->clips()) {
    for (flatbuffers::uoffset_t i = 0; i < db->clips()->size(); ++i) {
      const fb::Clip* c = db->clips()->Get(i);
      if (c->start() >= c->end() || c->end() > db->frames())
        return invalid("database clip ", i, ": frames [", c->start(), ", ", c->end(), ") are not inside [0, ",
                       db->frames(), ")");
      info.clips.push_back(Clip{c->name() ? c->name()->str() : std::string(), c->start(), c->end()});
    }
  }
  Status st = check_database_tensor(db->x(), "database x", db->frames(), m.x_layout.size, &info.x, &m.db_x);
  if (!st) return st;
  st = check_database_tensor(db->z(), "database z", db->frames(), m.z_size, &info.z, &m.db_z);
  if (!st) return st;
  if (db->z_keys()) {
    if (db->z()) return invalid("database: has both z and z_keys, expected one");
    st = check_latent_keys(db->z_keys(), db->frames(), m.z_size, info.clips, &info.z_keys, &m.db_keys);
    if (!st) return st;
  }
  if (db->y_corrections()) {
    st = check_corrections(db->y_corrections(), db->frames(), m.y_layout.size, &info.y_corrections, &m.db_corrections);
    if (!st) return st;
  }
  return check_database_tensor(db->y(), "database y", db->frames(), m.y_layout.size, &info.y, &m.db_y);
}

const layouts::SegmentRule* pose_rule(std::string_view name) noexcept {
  for (const layouts::SegmentRule& r : layouts::kPose)
    if (name == r.name) return &r;
  return nullptr;
}

// Finds the segments decode_pose reads by their names in schemas/layouts.json, with the sizes the
// table gives for this skeleton; a model may leave out all but the positions and rotations.
void resolve_pose_layout(Model::Impl& m) {
  detail::PoseLayout& p = m.pose_layout;
  const std::uint32_t stored = static_cast<std::uint32_t>(m.skeleton.joint_count()) - 1;
  auto find = [&](const char* name, int* offset) {
    const layouts::SegmentRule* rule = pose_rule(name);
    if (!rule) {  // the table renamed a segment the decoder reads
      p.problem = std::string("the pose layout table has no segment '") + name + "'";
      return;
    }
    const std::uint32_t size = rule->size + rule->per_joint * stored;
    const Segment* s = m.y_layout.find(name);
    if (!s) return;
    if (s->size != size) {
      p.problem = std::string("y segment '") + name + "' has " + std::to_string(s->size) + " values, expected " +
                  std::to_string(size) + " for " + std::to_string(stored) + " joints";
      return;
    }
    *offset = static_cast<int>(s->offset);
  };
  find("local_position", &p.local_position);
  find("local_rotation_xform_xy", &p.local_rotation_xform_xy);
  find("local_velocity", &p.local_velocity);
  find("local_angular_velocity", &p.local_angular_velocity);
  find("root_velocity", &p.root_velocity);
  find("root_angular_velocity", &p.root_angular_velocity);
  find("contacts", &p.contacts);
  if (p.problem.empty() && p.local_position < 0) p.problem = "y layout has no 'local_position' segment";
  if (p.problem.empty() && p.local_rotation_xform_xy < 0)
    p.problem = "y layout has no 'local_rotation_xform_xy' segment";
}

}  // namespace

Status validate_model(Model::Impl& m) {
  const fb::Model* r = m.root;
  m.producer = r->producer() ? r->producer()->str() : std::string();
  if (r->metadata()) {
    for (const fb::KeyValue* kv : *r->metadata())
      m.metadata.emplace_back(kv->key() ? kv->key()->str() : std::string(),
                              kv->value() ? kv->value()->str() : std::string());
  }
  Status st = check_skeleton(r->skeleton(), &m.skeleton);
  if (!st) return st;
  if (!(st = check_layout(r->x_layout(), "x layout", &m.x_layout))) return st;
  if (!(st = check_layout(r->y_layout(), "y layout", &m.y_layout))) return st;
  resolve_pose_layout(m);
  m.z_size = r->z_size();
  if (m.z_size > kMaxVectorSize) return invalid("z_size ", m.z_size, " is above ", kMaxVectorSize);
  if (r->networks()) {
    for (const fb::Network* net : *r->networks()) {
      NetworkInfo info;
      if (!(st = check_network(net, &info))) return st;
      const int role = static_cast<int>(info.role);
      if (m.network_by_role[role]) return invalid(network_role_name(info.role), ": appears twice");
      if (!(st = check_network_sizes(info, m.x_layout.size, m.y_layout.size, m.z_size))) return st;
      m.network_by_role[role] = net;
      m.networks.push_back(std::move(info));
    }
  }
  return check_database(m);
}

}  // namespace lmm::detail
