// The library's way into a Model: Model::impl() and the constructor from an Impl are private,
// open to detail::ModelAccess only, so that no program outside lib/ reaches a model's insides.
#pragma once

#include <memory>
#include <utility>

#include "format/model_impl.h"

namespace lmm::detail {

struct ModelAccess {
  static const Model::Impl& impl(const Model& model) noexcept { return model.impl(); }
  static Model make(std::unique_ptr<Model::Impl> impl) noexcept { return Model(std::move(impl)); }
};

}  // namespace lmm::detail
