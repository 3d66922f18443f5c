// The library's way into a Model: Model::impl() and the constructor from an Impl are private,
// open to detail::ModelAccess only, so that no program outside lib/ reaches a model's insides.
#pragma once

#include <memory>
#include <string>
#include <utility>

#include "format/model_impl.h"

namespace lmm::detail {

struct ModelAccess {
  static const Model::Impl& impl(const Model& model) noexcept { return model.impl(); }
  static Model make(std::unique_ptr<Model::Impl> impl) noexcept { return Model(std::move(impl)); }
  // Every call that takes a model starts here: an empty one (default-constructed, moved from) is
  // refused by name rather than read as a model without networks or data.
  static Status check_loaded(const Model& model, const char* call) {
    if (!model.empty()) return Status::success();
    return Status(
        ErrorCode::InvalidArgument,
        std::string(call) + ": the model is empty (default-constructed or moved from): load one into it first");
  }
};

}  // namespace lmm::detail
