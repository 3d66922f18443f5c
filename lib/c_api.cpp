// The C API (lmm/lmm_c.h): each call checks its pointers, wraps the caller's arrays in spans and
// hands them to the C++ call of the same name, then turns the Status into a code and this
// thread's message. Nothing may escape as an exception: the handles are made with nothrow new,
// and the only other allocations (the loaders', the message) are caught.
#include "lmm/lmm_c.h"

#include <memory>
#include <new>
#include <string>
#include <type_traits>

#include "lmm/allocator.h"
#include "lmm/character.h"
#include "lmm/decompress.h"
#include "lmm/kernel_path.h"
#include "lmm/matching.h"
#include "lmm/model.h"
#include "lmm/pose.h"
#include "lmm/search.h"
#include "lmm/status.h"
#include "lmm/version.h"
#include "lmm/workspace.h"
#include "util/exceptions.h"

struct lmm_model {
  lmm::Model model;
};

struct lmm_workspace {
  const lmm_model* owner = nullptr;  // the model it was made for (its sizes, its skeleton)
  lmm::Workspace workspace;
  lmm::Pose pose;  // decode_pose's output, sized once for the owner's skeleton
};

struct lmm_search_index {
  const lmm_model* owner = nullptr;
  lmm::SearchIndex index;
};

struct lmm_character {
  const lmm_model* owner = nullptr;
  lmm::Character character;
  lmm::TickScratch scratch;  // one character's: the C API ticks characters one at a time
};

namespace {

// One code per lmm::ErrorCode, in order: checked here so that the two lists cannot drift apart.
#define LMM_SAME(c, cpp) static_assert(static_cast<int>(c) == static_cast<int>(cpp), #c " is not " #cpp)
LMM_SAME(LMM_OK, lmm::ErrorCode::Ok);
LMM_SAME(LMM_ERROR_IO, lmm::ErrorCode::IoError);
LMM_SAME(LMM_ERROR_TRUNCATED, lmm::ErrorCode::Truncated);
LMM_SAME(LMM_ERROR_WRONG_IDENTIFIER, lmm::ErrorCode::WrongIdentifier);
LMM_SAME(LMM_ERROR_UNSUPPORTED_VERSION, lmm::ErrorCode::UnsupportedVersion);
LMM_SAME(LMM_ERROR_CORRUPT_FILE, lmm::ErrorCode::CorruptFile);
LMM_SAME(LMM_ERROR_INVALID_MODEL, lmm::ErrorCode::InvalidModel);
LMM_SAME(LMM_ERROR_MISSING_DATA, lmm::ErrorCode::MissingData);
LMM_SAME(LMM_ERROR_INVALID_ARGUMENT, lmm::ErrorCode::InvalidArgument);
LMM_SAME(LMM_ERROR_OUT_OF_RANGE, lmm::ErrorCode::OutOfRange);
LMM_SAME(LMM_ERROR_WORKSPACE_TOO_SMALL, lmm::ErrorCode::WorkspaceTooSmall);
LMM_SAME(LMM_ERROR_UNSUPPORTED, lmm::ErrorCode::Unsupported);
LMM_SAME(LMM_ERROR_NON_FINITE, lmm::ErrorCode::NonFinite);
LMM_SAME(LMM_NETWORK_COMPRESSOR, lmm::NetworkRole::Compressor);
LMM_SAME(LMM_NETWORK_DECOMPRESSOR, lmm::NetworkRole::Decompressor);
LMM_SAME(LMM_NETWORK_STEPPER, lmm::NetworkRole::Stepper);
LMM_SAME(LMM_NETWORK_PROJECTOR, lmm::NetworkRole::Projector);
LMM_SAME(LMM_CHARACTER_BASIC, lmm::CharacterMode::Basic);
LMM_SAME(LMM_CHARACTER_LEARNED, lmm::CharacterMode::Learned);
#undef LMM_SAME

thread_local std::string last_message;

void append(std::string& s, const char* text) { s += text; }
void append(std::string& s, const std::string& text) { s += text; }
template <class Number, class = std::enable_if_t<std::is_arithmetic_v<Number>>>
void append(std::string& s, Number n) {
  s += std::to_string(n);
}

// Sets this thread's message to the parts, joined, and returns `code`. With no memory for the
// message it is left empty: the code still tells.
template <class... Parts>
lmm_error fail(lmm_error code, const Parts&... parts) noexcept {
  LMM_TRY {
    last_message.clear();
    (append(last_message, parts), ...);
  }
  LMM_CATCH_BAD_ALLOC(last_message.clear();)
  return code;
}

lmm_error report(const lmm::Status& status) noexcept {
  if (status.ok()) {
    last_message.clear();  // keeps its capacity: no allocation on the hot path
    return LMM_OK;
  }
  return fail(static_cast<lmm_error>(status.code()), status.message());
}

lmm_error bad_argument(const char* call, const char* what) noexcept {
  return fail(LMM_ERROR_INVALID_ARGUMENT, call, ": ", what);
}

// A caller's array as a span: null is accepted only with a zero count.
template <class T>
bool as_span(T* data, std::size_t count, lmm::Span<T>* out) noexcept {
  if (data == nullptr && count != 0) return false;
  *out = lmm::Span<T>(data, count);
  return true;
}

// The checks every call on (model, workspace) starts with.
lmm_error check_pair(const char* call, const lmm_model* model, const lmm_workspace* workspace) noexcept {
  if (model == nullptr) return bad_argument(call, "the model is null");
  if (workspace == nullptr) return bad_argument(call, "the workspace is null");
  if (workspace->owner != model) return bad_argument(call, "the workspace was made for another model");
  return LMM_OK;
}

template <class Load>
lmm_error load(const char* call, lmm_model** out, Load&& load_model) noexcept {
  if (out == nullptr) return bad_argument(call, "the output pointer is null");
  *out = nullptr;
  LMM_TRY {
    lmm::Result<lmm::Model> loaded = load_model();
    if (!loaded) return report(loaded.status());
    lmm_model* handle = new (std::nothrow) lmm_model{std::move(*loaded)};
    if (handle == nullptr) return fail(LMM_ERROR_IO, "out of memory for the model handle");
    *out = handle;
    return report(lmm::Status::success());
  }
  LMM_CATCH_BAD_ALLOC(return fail(LMM_ERROR_IO, "out of memory while loading");)
}

// From the caller's bytes: copied, or borrowed in place.
lmm_error load_bytes(const char* call, const void* bytes, std::size_t size, lmm_model** out, bool borrow,
                     const char* name = nullptr) noexcept {
  lmm::Span<const std::uint8_t> span;
  if (!as_span(static_cast<const std::uint8_t*>(bytes), size, &span)) {
    if (out) *out = nullptr;
    return bad_argument(call, "the bytes are null");
  }
  return load(call, out, [&] {
    if (borrow) return lmm::Model::load_borrowed(span);
    return name ? lmm::Model::load_memory(span, {}, name) : lmm::Model::load_memory(span);
  });
}

}  // namespace

extern "C" {

const char* lmm_version(int* major, int* minor, int* patch) {
  const lmm::Version v = lmm::version();
  if (major) *major = v.major;
  if (minor) *minor = v.minor;
  if (patch) *patch = v.patch;
  return lmm::version_string();
}

uint32_t lmm_format_version(void) { return lmm::kFormatVersion; }

const char* lmm_default_kernel_path(void) { return lmm::kernel_path_name(lmm::default_kernel_path()); }

const char* lmm_error_name(lmm_error error) {
  if (error < LMM_OK || error > LMM_ERROR_NON_FINITE) return "unknown";
  return lmm::error_code_name(static_cast<lmm::ErrorCode>(error));
}

const char* lmm_last_error_message(void) { return last_message.c_str(); }

lmm_error lmm_set_allocator(void* (*allocate)(void* user, size_t bytes, size_t alignment),
                            void (*deallocate)(void* user, void* memory, size_t bytes), void* user) {
  LMM_TRY { return report(lmm::set_allocator(lmm::Allocator{allocate, deallocate, user})); }
  LMM_CATCH_BAD_ALLOC(return fail(LMM_ERROR_INVALID_ARGUMENT, "lmm_set_allocator: out of memory");)
}

lmm_error lmm_model_load_file(const char* path, lmm_model** out) {
  if (path == nullptr) {
    if (out) *out = nullptr;
    return bad_argument("lmm_model_load_file", "the path is null");
  }
  return load("lmm_model_load_file", out, [&] { return lmm::Model::load_file(path); });
}

lmm_error lmm_model_load_memory(const void* bytes, size_t size, lmm_model** out) {
  return load_bytes("lmm_model_load_memory", bytes, size, out, false);
}

lmm_error lmm_model_load_memory_named(const void* bytes, size_t size, const char* name, lmm_model** out) {
  return load_bytes("lmm_model_load_memory_named", bytes, size, out, false, name);
}

lmm_error lmm_model_load_borrowed(const void* bytes, size_t size, lmm_model** out) {
  return load_bytes("lmm_model_load_borrowed", bytes, size, out, true);
}

void lmm_model_free(lmm_model* model) { delete model; }

uint32_t lmm_model_feature_size(const lmm_model* model) { return model ? model->model.feature_size() : 0; }
uint32_t lmm_model_latent_size(const lmm_model* model) { return model ? model->model.latent_size() : 0; }
uint32_t lmm_model_pose_size(const lmm_model* model) { return model ? model->model.pose_size() : 0; }
uint32_t lmm_model_joint_count(const lmm_model* model) {
  return model ? static_cast<uint32_t>(model->model.skeleton().joint_count()) : 0;
}
uint32_t lmm_model_frame_count(const lmm_model* model) { return model ? model->model.database().frames : 0; }
float lmm_model_fps(const lmm_model* model) { return model ? model->model.skeleton().fps : 0.0f; }

int lmm_model_has_network(const lmm_model* model, lmm_network network) {
  if (model == nullptr || network < LMM_NETWORK_COMPRESSOR || network > LMM_NETWORK_PROJECTOR) return 0;
  return model->model.network(static_cast<lmm::NetworkRole>(network)) != nullptr ? 1 : 0;
}

lmm_error lmm_model_joint(const lmm_model* model, uint32_t joint, const char** name, int32_t* parent, float* offset) {
  if (model == nullptr) return bad_argument("lmm_model_joint", "the model is null");
  const lmm::Skeleton& s = model->model.skeleton();
  if (joint >= s.joint_count())
    return fail(LMM_ERROR_OUT_OF_RANGE, "lmm_model_joint: joint ", joint, " is past the skeleton's ", s.joint_count(),
                " joints");
  if (name) *name = s.names[joint].c_str();
  if (parent) *parent = s.parents[joint];
  if (offset)
    for (int k = 0; k < 3; ++k) offset[k] = s.offsets[3 * joint + k];
  return report(lmm::Status::success());
}

lmm_error lmm_workspace_create(const lmm_model* model, size_t max_batch, lmm_workspace** out) {
  if (out == nullptr) return bad_argument("lmm_workspace_create", "the output pointer is null");
  *out = nullptr;
  if (model == nullptr) return bad_argument("lmm_workspace_create", "the model is null");
  if (max_batch == 0) return bad_argument("lmm_workspace_create", "max_batch must be at least 1");
  LMM_TRY {
    std::unique_ptr<lmm_workspace> w(new (std::nothrow) lmm_workspace);
    if (w == nullptr) return fail(LMM_ERROR_IO, "lmm_workspace_create: out of memory");
    w->owner = model;
    w->workspace = lmm::Workspace(model->model, max_batch);
    w->pose = lmm::Pose(model->model.skeleton());
    if (w->workspace.max_batch() == 0)
      return fail(LMM_ERROR_IO, "lmm_workspace_create: out of memory for the workspace");
    *out = w.release();
    return report(lmm::Status::success());
  }
  LMM_CATCH_BAD_ALLOC(return fail(LMM_ERROR_IO, "lmm_workspace_create: out of memory");)
}

void lmm_workspace_free(lmm_workspace* workspace) { delete workspace; }

lmm_error lmm_decompress(const lmm_model* model, lmm_workspace* workspace, const float* x, size_t x_count,
                         const float* z, size_t z_count, float* y, size_t y_count) {
  const char* call = "lmm_decompress";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const float> xs, zs;
  lmm::Span<float> ys;
  if (!as_span(x, x_count, &xs) || !as_span(z, z_count, &zs) || !as_span(y, y_count, &ys))
    return bad_argument(call, "an array is null");
  return report(lmm::decompress(model->model, xs, zs, workspace->workspace, ys));
}

lmm_error lmm_decompress_frame(const lmm_model* model, lmm_workspace* workspace, uint32_t frame, float* y,
                               size_t y_count) {
  const char* call = "lmm_decompress_frame";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<float> ys;
  if (!as_span(y, y_count, &ys)) return bad_argument(call, "y is null");
  return report(lmm::decompress_frame(model->model, frame, workspace->workspace, ys));
}

lmm_error lmm_decompress_batch(const lmm_model* model, lmm_workspace* workspace, size_t rows, const float* x,
                               size_t x_count, const float* z, size_t z_count, float* y, size_t y_count) {
  const char* call = "lmm_decompress_batch";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const float> xs, zs;
  lmm::Span<float> ys;
  if (!as_span(x, x_count, &xs) || !as_span(z, z_count, &zs) || !as_span(y, y_count, &ys))
    return bad_argument(call, "an array is null");
  return report(lmm::decompress_batch(model->model, rows, xs, zs, workspace->workspace, ys));
}

lmm_error lmm_decompress_frames(const lmm_model* model, lmm_workspace* workspace, const uint32_t* frames,
                                size_t frame_count, float* y, size_t y_count) {
  const char* call = "lmm_decompress_frames";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const std::uint32_t> fs;
  lmm::Span<float> ys;
  if (!as_span(frames, frame_count, &fs) || !as_span(y, y_count, &ys)) return bad_argument(call, "an array is null");
  return report(lmm::decompress_frames(model->model, fs, workspace->workspace, ys));
}

lmm_error lmm_lookup_raw_frame(const lmm_model* model, uint32_t frame, float* y, size_t y_count) {
  const char* call = "lmm_lookup_raw_frame";
  if (model == nullptr) return bad_argument(call, "the model is null");
  lmm::Span<float> ys;
  if (!as_span(y, y_count, &ys)) return bad_argument(call, "y is null");
  return report(lmm::lookup_raw_frame(model->model, frame, ys));
}

lmm_error lmm_evaluate_network(const lmm_model* model, lmm_workspace* workspace, lmm_network network,
                               const float* input, size_t input_count, float* output, size_t output_count) {
  const char* call = "lmm_evaluate_network";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  if (network < LMM_NETWORK_COMPRESSOR || network > LMM_NETWORK_PROJECTOR) return bad_argument(call, "unknown network");
  lmm::Span<const float> in;
  lmm::Span<float> out;
  if (!as_span(input, input_count, &in) || !as_span(output, output_count, &out))
    return bad_argument(call, "an array is null");
  return report(
      lmm::evaluate_network(model->model, static_cast<lmm::NetworkRole>(network), in, workspace->workspace, out));
}

lmm_error lmm_step(const lmm_model* model, lmm_workspace* workspace, const float* x, size_t x_count, const float* z,
                   size_t z_count, float* x_next, size_t x_next_count, float* z_next, size_t z_next_count) {
  const char* call = "lmm_step";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const float> xs, zs;
  lmm::Span<float> xn, zn;
  if (!as_span(x, x_count, &xs) || !as_span(z, z_count, &zs) || !as_span(x_next, x_next_count, &xn) ||
      !as_span(z_next, z_next_count, &zn))
    return bad_argument(call, "an array is null");
  return report(lmm::step(model->model, xs, zs, workspace->workspace, xn, zn));
}

lmm_error lmm_project(const lmm_model* model, lmm_workspace* workspace, const float* query, size_t query_count,
                      float* x_out, size_t x_out_count, float* z_out, size_t z_out_count) {
  const char* call = "lmm_project";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const float> qs;
  lmm::Span<float> xo, zo;
  if (!as_span(query, query_count, &qs) || !as_span(x_out, x_out_count, &xo) || !as_span(z_out, z_out_count, &zo))
    return bad_argument(call, "an array is null");
  return report(lmm::project(model->model, qs, workspace->workspace, xo, zo));
}

lmm_error lmm_decode_pose(const lmm_model* model, lmm_workspace* workspace, const float* y, size_t y_count,
                          lmm_transform* local, lmm_transform* global, size_t joint_count) {
  const char* call = "lmm_decode_pose";
  if (lmm_error e = check_pair(call, model, workspace)) return e;
  lmm::Span<const float> ys;
  if (!as_span(y, y_count, &ys)) return bad_argument(call, "y is null");
  lmm::Pose& pose = workspace->pose;
  if ((local != nullptr || global != nullptr) && joint_count != pose.joint_count())
    return fail(LMM_ERROR_INVALID_ARGUMENT, call, ": joint_count is ", joint_count, ", the skeleton has ",
                pose.joint_count(), " joints");
  const lmm::Status status = lmm::decode_pose(model->model, ys, pose);
  if (!status) return report(status);
  for (std::size_t j = 0; j < pose.joint_count(); ++j) {
    if (local) {
      const lmm::Quat& q = pose.local_rotations[j];
      const lmm::Vec3& p = pose.local_positions[j];
      local[j] = lmm_transform{{q.w, q.x, q.y, q.z}, {p.x, p.y, p.z}};
    }
    if (global) {
      const lmm::Quat& q = pose.global_rotations[j];
      const lmm::Vec3& p = pose.global_positions[j];
      global[j] = lmm_transform{{q.w, q.x, q.y, q.z}, {p.x, p.y, p.z}};
    }
  }
  return report(status);
}

lmm_error lmm_search_index_build(const lmm_model* model, lmm_search_index** out) {
  const char* call = "lmm_search_index_build";
  if (out == nullptr) return bad_argument(call, "the output pointer is null");
  *out = nullptr;
  if (model == nullptr) return bad_argument(call, "the model is null");
  LMM_TRY {
    lmm::Result<lmm::SearchIndex> built = lmm::SearchIndex::build(model->model);
    if (!built) return report(built.status());
    lmm_search_index* handle = new (std::nothrow) lmm_search_index{model, std::move(*built)};
    if (handle == nullptr) return fail(LMM_ERROR_IO, "lmm_search_index_build: out of memory");
    *out = handle;
    return report(lmm::Status::success());
  }
  LMM_CATCH_BAD_ALLOC(return fail(LMM_ERROR_IO, "lmm_search_index_build: out of memory");)
}

void lmm_search_index_free(lmm_search_index* index) { delete index; }

lmm_error lmm_character_create(const lmm_model* model, const lmm_search_index* index, lmm_character_mode mode,
                               const float* position, float heading, lmm_character** out) {
  const char* call = "lmm_character_create";
  if (out == nullptr) return bad_argument(call, "the output pointer is null");
  *out = nullptr;
  if (model == nullptr) return bad_argument(call, "the model is null");
  if (mode != LMM_CHARACTER_BASIC && mode != LMM_CHARACTER_LEARNED) return bad_argument(call, "unknown mode");
  if (mode == LMM_CHARACTER_BASIC && index == nullptr) return bad_argument(call, "basic mode needs a search index");
  if (index != nullptr && index->owner != model) return bad_argument(call, "the index was built from another model");
  lmm::CharacterSettings settings;
  settings.mode = static_cast<lmm::CharacterMode>(mode);
  const lmm::Vec3 at = position ? lmm::Vec3{position[0], position[1], position[2]} : lmm::Vec3{};
  LMM_TRY {
    lmm::Result<lmm::Character> made =
        lmm::Character::create(model->model, index ? &index->index : nullptr, settings, at, heading);
    if (!made) return report(made.status());
    std::unique_ptr<lmm_character> c(new (std::nothrow) lmm_character{model, std::move(*made), {}});
    if (c == nullptr) return fail(LMM_ERROR_IO, "lmm_character_create: out of memory");
    c->scratch = lmm::TickScratch(model->model, 1);
    *out = c.release();
    return report(lmm::Status::success());
  }
  LMM_CATCH_BAD_ALLOC(return fail(LMM_ERROR_IO, "lmm_character_create: out of memory");)
}

void lmm_character_free(lmm_character* character) { delete character; }

lmm_error lmm_character_tick(lmm_character* character, const lmm_pad* pad, float dt) {
  if (character == nullptr) return bad_argument("lmm_character_tick", "the character is null");
  lmm::PadInput input;
  if (pad != nullptr) {
    input.stick_x = pad->stick_x;
    input.stick_y = pad->stick_y;
    input.run = pad->run != 0;
    input.strafe = pad->strafe != 0;
    input.face_x = pad->face_x;
    input.face_y = pad->face_y;
  }
  return report(character->character.tick(input, dt, character->scratch));
}

lmm_error lmm_character_pose(const lmm_character* character, lmm_transform* world, size_t joint_count) {
  const char* call = "lmm_character_pose";
  if (character == nullptr) return bad_argument(call, "the character is null");
  const lmm::Pose& pose = character->character.pose();
  if (world == nullptr) return bad_argument(call, "the output array is null");
  if (joint_count != pose.joint_count()) return bad_argument(call, "joint_count is not the skeleton's");
  for (std::size_t j = 0; j < joint_count; ++j) {
    const lmm::Quat& q = pose.global_rotations[j];
    const lmm::Vec3& p = pose.global_positions[j];
    world[j] = lmm_transform{{q.w, q.x, q.y, q.z}, {p.x, p.y, p.z}};
  }
  return report(lmm::Status::success());
}

}  // extern "C"
