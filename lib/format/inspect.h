// Read-only views of a loaded model's insides for the programs built beside the library that
// measure it (bench/), in the library's own types: no FlatBuffers, no Model::Impl. Internal: not
// installed, not part of the public API.
#pragma once

#include <cstdint>
#include <vector>

#include "lmm/kernel_path.h"
#include "lmm/model.h"
#include "lmm/span.h"
#include "lmm/status.h"

namespace lmm::detail {
struct PackedNetwork;
struct KernelSet;
}  // namespace lmm::detail

namespace lmm::detail {

// One float32 dense layer as stored: weights row-major, outputs x inputs.
struct DenseView {
  std::uint32_t inputs = 0, outputs = 0;
  Activation activation = Activation::None;
  Span<const float> weights, bias;
};

// A float32 network as stored: input normalisation, layers, output de-normalisation.
struct FloatNetworkView {
  std::vector<DenseView> layers;
  Span<const float> input_mean, input_std, output_mean, output_std;
};

// The network of `role` as stored (views into the model's bytes). MissingData when the model has
// no such network, InvalidArgument when one of its layers is not float32.
Status float_network_view(const Model& model, NetworkRole role, FloatNetworkView* out);

// The database's y rows as stored, frames x pose_size(), when they are float32; empty otherwise.
Span<const float> database_y_f32(const Model& model) noexcept;

// The reference evaluator's float network (lmm/reference.h), layer by layer: (*layers)[0] is the
// normalised input, (*layers)[l + 1] the output of layer l (the last one before the output
// de-normalisation). The same errors as reference_evaluate; InvalidArgument for int8 networks.
Status reference_float_activations(const Model& model, NetworkRole role, Span<const float> input,
                                   std::vector<std::vector<double>>* layers);

// Whether `path` is available and its float kernels are not those of an available path before it
// (available_kernel_paths() order): false on the paths whose own kernels are int8 only (VNNI, dot
// product).
bool kernel_path_has_own_float_kernels(KernelPath path);

// The network of `role` as repacked at load for the model's kernel path, and that path's kernels
// (kernels/packed.h, kernels/kernels.h): the kernel experiments time its layers one at a time.
// nullptr when the model has no such network.
const PackedNetwork* packed_network(const Model& model, NetworkRole role) noexcept;
const KernelSet& model_kernels(const Model& model) noexcept;

}  // namespace lmm::detail
