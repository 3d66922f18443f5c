// micro::load: the model validated in place, without a heap. The same envelope and FlatBuffers
// verifier as the full loader (format/load.cpp), then the checks of format/validate.cpp that a
// network run or a frame read relies on, with the same bounds (format/bounds.h) and predicates
// (format/predicates.h); its messages are static strings instead of the full loader's
// detailed ones. tests/cpp/test_micro.cpp holds the two loaders to each other on valid and
// corrupted files.
#include <cmath>
#include <cstring>

#include "format/bounds.h"
#include "format/predicates.h"
#include "kernels/int8_rules.h"
#include "lmm/micro.h"
#include "lmm_generated.h"
#include "lmm_layouts.h"
#include "micro/micro_impl.h"
#include "util/half.h"

namespace lmm::micro {
namespace {

using detail::first_non_finite;
using detail::first_out_of_bounds;
using detail::length;
using detail::scale_in_bounds;
using detail::stored_values;

Error fail(ErrorCode code, const char* message, int network = -1, int layer = -1) noexcept {
  return Error{code, message, network, layer};
}
Error invalid(const char* message, int network = -1, int layer = -1) noexcept {
  return fail(ErrorCode::InvalidModel, message, network, layer);
}

std::uint32_t read_u32(const std::uint8_t* p) noexcept {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

bool finite_vector(const flatbuffers::Vector<float>* v) noexcept {
  return !v || first_non_finite(v->data(), v->size()) < 0;
}
bool bounded_vector(const flatbuffers::Vector<float>* v) noexcept {
  return !v || first_out_of_bounds(v->data(), v->size()) < 0;
}

// Scales (one per row or column, in bounds) and optional offsets (as many, bounded).
bool scales_ok(const fb::Tensor* t, std::uint64_t expected) noexcept {
  if (length(t->scales()) != expected) return false;
  for (flatbuffers::uoffset_t i = 0; i < expected; ++i)
    if (!scale_in_bounds(t->scales()->Get(i))) return false;
  if (t->offsets() && length(t->offsets()) != expected) return false;
  return bounded_vector(t->offsets());
}

// A weight tensor [outputs, inputs]: float32, or int8 in [-kInt8Max, kInt8Max] with one scale per
// output row and no offsets.
const char* weight_problem(const fb::Tensor* t, std::uint32_t outputs, std::uint32_t inputs) noexcept {
  if (t->dtype() != fb::DType_F32 && t->dtype() != fb::DType_I8) return "weights: dtype is not float32 or int8";
  if (t->rows() != outputs || t->cols() != inputs) return "weights: shape is not outputs x inputs";
  const std::uint64_t values = std::uint64_t(outputs) * inputs;
  if (stored_values(t) != values) return "weights: wrong number of values";
  if (t->dtype() == fb::DType_F32) return finite_vector(t->f32()) ? nullptr : "weights: a value is not finite";
  if (t->scale_axis() != fb::ScaleAxis_Row) return "weights: int8 scales must be per output row";
  if (t->offsets()) return "weights: int8 weights are symmetric and take no offsets";
  const std::int8_t* w = t->i8()->data();
  for (std::uint64_t i = 0; i < values; ++i)
    if (w[i] < -detail::kInt8Max) return "weights: an int8 weight is -128 (symmetric range is [-127, 127])";
  return scales_ok(t, outputs) ? nullptr : "weights: scales missing or out of bounds";
}

// A database tensor [frames, cols]: any dtype; quantised ones with per-column scales.
const char* database_problem(const fb::Tensor* t, std::uint32_t frames, std::uint32_t cols) noexcept {
  if (cols == 0) return "database: a tensor is present but its size in the model is 0";
  if (t->dtype() < fb::DType_MIN || t->dtype() > fb::DType_MAX) return "database: unknown dtype";
  if (t->rows() != frames || t->cols() != cols) return "database: a tensor's shape is not frames x size";
  const std::uint64_t values =
      t->dtype() == fb::DType_I4 ? std::uint64_t(frames) * ((cols + 1) / 2) : std::uint64_t(frames) * cols;
  if (stored_values(t) != values) return "database: a tensor has the wrong number of values";
  switch (t->dtype()) {
    case fb::DType_F32: return finite_vector(t->f32()) ? nullptr : "database: a value is not finite";
    case fb::DType_F16:
      for (flatbuffers::uoffset_t i = 0; i < values; ++i)
        if (!detail::half_is_finite(t->f16()->Get(i))) return "database: a value is not finite";
      return t->scales() || t->offsets() ? "database: float16 data takes no scales or offsets" : nullptr;
    case fb::DType_I8:
    case fb::DType_I4:
      if (t->scale_axis() != fb::ScaleAxis_Column) return "database: scales must be per column";
      return scales_ok(t, cols) ? nullptr : "database: scales or offsets missing or out of bounds";
  }
  return nullptr;
}

// Means bounded, stds in bounds (an output std may be 0: that output is its mean).
bool normalisation_ok(const flatbuffers::Vector<float>* mean, const flatbuffers::Vector<float>* stdev, std::uint64_t n,
                      bool zero_allowed) noexcept {
  if (length(mean) != n || length(stdev) != n || !bounded_vector(mean)) return false;
  for (flatbuffers::uoffset_t i = 0; i < n; ++i) {
    const float s = stdev->Get(i);
    if (!(scale_in_bounds(s) || (zero_allowed && s == 0.0f))) return false;
  }
  return true;
}

Error check_network(const fb::Network* net, int role, std::uint32_t* inputs, std::uint32_t* outputs) noexcept {
  const flatbuffers::uoffset_t count = net->layers() ? net->layers()->size() : 0;
  if (count == 0) return invalid("network: has no layers", role);
  if (count > detail::kMaxLayers) return invalid("network: too many layers", role);
  for (flatbuffers::uoffset_t l = 0; l < count; ++l) {
    const fb::Dense* d = net->layers()->Get(l);
    const int layer = static_cast<int>(l) + 1;
    if (d->inputs() == 0 || d->outputs() == 0 || d->inputs() > detail::kMaxVectorSize ||
        d->outputs() > detail::kMaxVectorSize)
      return invalid("layer: inputs or outputs are 0 or too many", role, layer);
    if (l > 0 && d->inputs() != net->layers()->Get(l - 1)->outputs())
      return invalid("layer: inputs differ from the previous layer's outputs", role, layer);
    if (d->activation() < fb::Activation_MIN || d->activation() > fb::Activation_MAX)
      return invalid("layer: unknown activation", role, layer);
    if (!d->weight()) return invalid("layer: has no weights", role, layer);
    if (const char* problem = weight_problem(d->weight(), d->outputs(), d->inputs()))
      return invalid(problem, role, layer);
    if (length(d->bias()) != d->outputs() || !finite_vector(d->bias()))
      return invalid("layer: bias missing, of the wrong size or not finite", role, layer);
    const fb::ActivationQuant* q = d->input_quant();
    if (d->weight()->dtype() == fb::DType_I8) {
      if (!q) return invalid("layer: int8 weights need an input activation scale", role, layer);
      if (!scale_in_bounds(q->scale())) return invalid("layer: input activation scale out of bounds", role, layer);
      if (q->qmin() < -detail::kInt8Max || q->qmax() > detail::kInt8Max || q->qmin() >= q->qmax())
        return invalid("layer: input activation range is not inside [-127, 127]", role, layer);
    } else if (q) {
      return invalid("layer: float32 weights take no input activation scale", role, layer);
    }
  }
  *inputs = net->layers()->Get(0)->inputs();
  *outputs = net->layers()->Get(count - 1)->outputs();
  if (!normalisation_ok(net->input_mean(), net->input_std(), *inputs, false))
    return invalid("network: input mean or std missing, of the wrong size or out of bounds", role);
  if (!normalisation_ok(net->output_mean(), net->output_std(), *outputs, true))
    return invalid("network: output mean or std missing, of the wrong size or out of bounds", role);
  return Error{};
}

// The sizes each role's network must have (format/validate.cpp, check_network_sizes).
bool sizes_ok(int role, std::uint64_t in, std::uint64_t out, std::uint64_t x, std::uint64_t y,
              std::uint64_t z) noexcept {
  switch (static_cast<NetworkRole>(role)) {
    case NetworkRole::Decompressor: return in == x + z && out == y;
    case NetworkRole::Compressor: return in >= y && out == z;
    case NetworkRole::Stepper: return in == x + z && out == x + z;
    case NetworkRole::Projector: return in == x && out == x + z;
  }
  return false;
}

std::uint32_t layout_size(const fb::Layout* layout) noexcept { return layout ? layout->size() : 0; }

// Parents precede their children: parents[0] = -1, 0 <= parents[j] < j.
bool parents_ok(const flatbuffers::Vector<std::int16_t>* parents) noexcept {
  for (flatbuffers::uoffset_t j = 0; j < parents->size(); ++j) {
    const int p = parents->Get(j);
    if (j == 0 ? p != -1 : (p < 0 || p >= static_cast<int>(j))) return false;
  }
  return true;
}

// The offset in y of pose segment `name` (schemas/layouts.json's per-joint segment), -1 when the
// layout lacks it or gives it another size than the table does for this skeleton.
std::int32_t pose_segment(const fb::Layout* layout, const char* name, std::uint32_t joints) noexcept {
  std::uint32_t per_joint = 0;
  for (const layouts::SegmentRule& r : layouts::kPose)
    if (std::strcmp(r.name, name) == 0) per_joint = r.per_joint;
  if (per_joint == 0 || !layout->segments()) return -1;
  for (const fb::Segment* seg : *layout->segments()) {
    if (!seg->name() || std::strcmp(seg->name()->c_str(), name) != 0) continue;
    if (seg->size() != per_joint * (joints - 1) || std::uint64_t(seg->offset()) + seg->size() > layout->size())
      return -1;
    return static_cast<std::int32_t>(seg->offset());
  }
  return -1;
}

Error check_model(const fb::Model* root, Model* m) noexcept {
  const fb::Skeleton* s = root->skeleton();
  if (!s || length(s->parents()) == 0 || length(s->parents()) > detail::kMaxJoints)
    return invalid("skeleton: missing, or without joints, or with too many");
  m->joint_count = s->parents()->size();
  if (!parents_ok(s->parents())) return invalid("skeleton: a parent does not precede its joint");
  m->feature_size = layout_size(root->x_layout());
  m->pose_size = layout_size(root->y_layout());
  m->latent_size = root->z_size();
  if (m->feature_size == 0 || m->pose_size == 0 || m->feature_size > detail::kMaxVectorSize ||
      m->pose_size > detail::kMaxVectorSize || m->latent_size > detail::kMaxVectorSize)
    return invalid("layouts: x or y missing, or a size of x, y or z out of bounds");
  m->pose_positions = pose_segment(root->y_layout(), "local_position", m->joint_count);
  m->pose_rotations = pose_segment(root->y_layout(), "local_rotation_xform_xy", m->joint_count);
  if (root->networks()) {
    for (const fb::Network* net : *root->networks()) {
      if (net->role() < fb::Role_MIN || net->role() > fb::Role_MAX) return invalid("network: unknown role");
      const int role = static_cast<int>(net->role());
      if (m->has(static_cast<NetworkRole>(role))) return invalid("network: appears twice", role);
      std::uint32_t in = 0, out = 0;
      if (Error e = check_network(net, role, &in, &out); !e) return e;
      if (!sizes_ok(role, in, out, m->feature_size, m->pose_size, m->latent_size))
        return invalid("network: inputs or outputs do not fit the model's x, y and z sizes", role);
      m->networks |= 1u << role;
    }
  }
  if (const fb::Database* db = root->database()) {
    const std::pair<const fb::Tensor*, std::uint32_t> tensors[] = {
        {db->x(), m->feature_size}, {db->z(), m->latent_size}, {db->y(), m->pose_size}};
    for (const auto& [t, cols] : tensors)
      if (t)
        if (const char* problem = database_problem(t, db->frames(), cols)) return invalid(problem);
    if (db->z() && db->z_keys()) return invalid("database: has both z and z_keys, expected one");
    m->frames = db->frames();
  }
  return Error{};
}

}  // namespace

const char* kernel_name(Kernel kernel) noexcept {
  switch (kernel) {
    case Kernel::Auto: return "auto";
    case Kernel::Scalar: return "scalar";
    case Kernel::Dsp: return "dsp";
  }
  return "unknown";
}

bool target_has_dsp() noexcept { return impl::kTargetHasDsp; }

Error load(Span<const std::uint8_t> bytes, Model* out, Kernel kernel) noexcept {
  if (!out) return fail(ErrorCode::InvalidArgument, "load: no Model to fill");
  *out = Model{};
  if (kernel != Kernel::Auto && kernel != Kernel::Scalar && kernel != Kernel::Dsp)
    return fail(ErrorCode::Unsupported, "load: unknown kernel");
  const std::uint8_t* data = bytes.data();
  const std::size_t size = bytes.size();
  if (size == 0 || !data) return fail(ErrorCode::Truncated, "load: the buffer is empty");
  if (reinterpret_cast<std::uintptr_t>(data) % kBufferAlignment != 0)
    return fail(ErrorCode::InvalidArgument, "load: the buffer must start on a 4-byte boundary");
  if (size < 12) return fail(ErrorCode::Truncated, "load: too short for an lmm model");
  if (std::memcmp(data + 8, fb::ModelIdentifier(), 4) != 0)
    return fail(ErrorCode::WrongIdentifier, "load: not an lmm model (the file identifier is not 'LMM1')");
  const std::uint64_t declared = std::uint64_t(read_u32(data)) + 4;
  if (declared > size) return fail(ErrorCode::Truncated, "load: truncated (shorter than its header declares)");
  if (declared < size) return fail(ErrorCode::CorruptFile, "load: unexpected bytes after those the header declares");
  flatbuffers::Verifier verifier(data, size);
  if (!fb::VerifySizePrefixedModelBuffer(verifier))
    return fail(ErrorCode::CorruptFile, "load: corrupt (the FlatBuffers verifier rejected it)");
  const fb::Model* root = fb::GetSizePrefixedModel(data);
  if (root->format_version() == 0) return fail(ErrorCode::CorruptFile, "load: format_version is missing");
  if (root->format_version() > kFormatVersion)
    return fail(ErrorCode::UnsupportedVersion, "load: the format version is newer than this runtime reads");
  Model m;
  if (Error e = check_model(root, &m); !e) return e;
  m.bytes = data;
  m.size = size;
  m.root = root;
  m.kernel = kernel == Kernel::Auto ? (impl::kTargetHasDsp ? Kernel::Dsp : Kernel::Scalar) : kernel;
  *out = m;
  return Error{};
}

}  // namespace lmm::micro
