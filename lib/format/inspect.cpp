// Read-only views of a loaded model for the benchmarks (format/inspect.h).
#include "format/inspect.h"

#include <string>

#include "format/model_access.h"
#include "kernels/kernels.h"

namespace lmm::detail {
namespace {

template <class T>
Span<const T> view(const flatbuffers::Vector<T>* v) noexcept {
  return v ? Span<const T>(v->data(), v->size()) : Span<const T>();
}

}  // namespace

Status float_network_view(const Model& model, NetworkRole role, FloatNetworkView* out) {
  const Model::Impl& m = ModelAccess::impl(model);
  const fb::Network* net = m.network_by_role[static_cast<int>(role)];
  if (!net) return Status(ErrorCode::MissingData, m.name + ": has no " + network_role_name(role));
  out->layers.clear();
  for (const fb::Dense* d : *net->layers()) {
    if (d->weight()->dtype() != fb::DType_F32)
      return Status(ErrorCode::InvalidArgument, m.name + ": the " + network_role_name(role) + " is not all float32");
    DenseView layer;
    layer.inputs = d->inputs();
    layer.outputs = d->outputs();
    layer.activation = static_cast<Activation>(d->activation());
    layer.weights = view(d->weight()->f32());
    layer.bias = view(d->bias());
    out->layers.push_back(layer);
  }
  out->input_mean = view(net->input_mean());
  out->input_std = view(net->input_std());
  out->output_mean = view(net->output_mean());
  out->output_std = view(net->output_std());
  return Status::success();
}

Span<const float> database_y_f32(const Model& model) noexcept {
  const TensorView& y = ModelAccess::impl(model).db_y;
  if (!y.present() || y.dtype != DType::F32) return {};
  return Span<const float>(static_cast<const float*>(y.data), std::size_t(y.rows) * y.cols);
}

bool kernel_path_has_own_float_kernels(KernelPath path) {
  if (!kernel_path_available(path)) return false;
  const KernelSet* set = kernel_set(path);
  for (KernelPath earlier : available_kernel_paths()) {
    if (earlier == path) return true;
    if (kernel_set(earlier)->dense_single == set->dense_single) return false;
  }
  return true;
}

const PackedNetwork* packed_network(const Model& model, NetworkRole role) noexcept {
  return ModelAccess::impl(model).packed_network(role);
}

const KernelSet& model_kernels(const Model& model) noexcept { return *ModelAccess::impl(model).kernels; }

}  // namespace lmm::detail
