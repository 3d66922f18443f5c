// lmm's C API: the runtime behind opaque handles and error codes, for engines and languages that
// do not take C++ (C, C#, Rust, Python's ctypes). No C++ type crosses it.
//
// Errors: every call that can fail returns an lmm_error (LMM_OK is 0); lmm_last_error_message()
// then says why, for the calling thread, until its next call into this API. Nothing here throws,
// aborts or reads through a null pointer: a null handle or a null array with a nonzero count is
// refused with LMM_ERROR_INVALID_ARGUMENT. Counts are numbers of floats (or of frames, of joints),
// checked against what the model needs; nothing is written to an output on an error.
//
// Threads: as in C++. A model is immutable once loaded and may be used by any number of threads
// at once; a workspace belongs to one thread at a time. The decompress, step, project and decode
// calls never allocate.
//
// Conventions (docs/conventions.md): metres, seconds, radians; quaternions are (w, x, y, z).
#ifndef LMM_LMM_C_H
#define LMM_LMM_C_H

#include <stddef.h>
#include <stdint.h>

#include "lmm/export.h"
#include "lmm/version.h"

#ifdef __cplusplus
extern "C" {
#endif

// The same codes, in the same order, as lmm::ErrorCode (lmm/status.h, which says what each means).
typedef enum lmm_error {
  LMM_OK = 0,
  LMM_ERROR_IO = 1,
  LMM_ERROR_TRUNCATED = 2,
  LMM_ERROR_WRONG_IDENTIFIER = 3,
  LMM_ERROR_UNSUPPORTED_VERSION = 4,
  LMM_ERROR_CORRUPT_FILE = 5,
  LMM_ERROR_INVALID_MODEL = 6,
  LMM_ERROR_MISSING_DATA = 7,
  LMM_ERROR_INVALID_ARGUMENT = 8,
  LMM_ERROR_OUT_OF_RANGE = 9,
  LMM_ERROR_WORKSPACE_TOO_SMALL = 10,
  LMM_ERROR_UNSUPPORTED = 11,
  LMM_ERROR_NON_FINITE = 12
} lmm_error;

// The networks a model file may hold (lmm::NetworkRole).
typedef enum lmm_network {
  LMM_NETWORK_COMPRESSOR = 0,
  LMM_NETWORK_DECOMPRESSOR = 1,
  LMM_NETWORK_STEPPER = 2,
  LMM_NETWORK_PROJECTOR = 3
} lmm_network;

// A loaded model (lmm::Model).
typedef struct lmm_model lmm_model;
// Scratch memory for one thread's calls on one model (lmm::Workspace, and room for a decoded pose).
typedef struct lmm_workspace lmm_workspace;

// One joint's transform: rotation (w, x, y, z), a unit quaternion; position in metres.
typedef struct lmm_transform {
  float rotation[4];
  float position[3];
} lmm_transform;

// The library's version ("major.minor.patch"); each pointer may be null.
LMM_API const char* lmm_version(int* major, int* minor, int* patch);
// The newest model format version this runtime reads (not the library's version).
LMM_API uint32_t lmm_format_version(void);
// The name of the kernel path models load with: the best one this build and CPU run, or the one
// the LMM_ARCH environment variable names ("scalar", "sse2", ..., "neon", "wasm"; lmm/kernel_path.h).
LMM_API const char* lmm_default_kernel_path(void);
// "ok", "io_error", ...: the name of an error code ("unknown" for a value that is none).
LMM_API const char* lmm_error_name(lmm_error error);
// Why this thread's last call failed ("" after a call that succeeded). Valid until the thread's
// next call into this API.
LMM_API const char* lmm_last_error_message(void);

// Routes lmm's large buffers (models' files and weights, workspaces) to the caller's allocator
// (lmm::set_allocator in lmm/allocator.h says the rules): `allocate` returns `bytes` aligned to
// `alignment`, or null; `deallocate` gives them back. Both null restores the default; exactly one
// null is LMM_ERROR_INVALID_ARGUMENT. Memory goes back to the allocator it came from.
LMM_API lmm_error lmm_set_allocator(void* (*allocate)(void* user, size_t bytes, size_t alignment),
                                    void (*deallocate)(void* user, void* memory, size_t bytes), void* user);

// Reads a model file (`path` in UTF-8, on Windows too). On success *out is a new model, to be freed with
// lmm_model_free; on an error *out is set to null.
LMM_API lmm_error lmm_model_load_file(const char* path, lmm_model** out);
// Loads a model from `size` bytes, copied: the caller's buffer may be freed afterwards.
LMM_API lmm_error lmm_model_load_memory(const void* bytes, size_t size, lmm_model** out);
// lmm_model_load_memory, with `name` (UTF-8; null: "<memory>") naming the model in its messages
// (a file name, a URL: what the bytes came from).
LMM_API lmm_error lmm_model_load_memory_named(const void* bytes, size_t size, const char* name, lmm_model** out);
// Loads a model from `size` bytes without copying them: the buffer must start on a 64-byte
// boundary and stay alive and unchanged until lmm_model_free.
LMM_API lmm_error lmm_model_load_borrowed(const void* bytes, size_t size, lmm_model** out);
// Frees a model (null is a no-op). Workspaces made for it must be freed first or not used again.
LMM_API void lmm_model_free(lmm_model* model);

// Sizes (0 for a null model): the feature vector x, the latent z, the pose vector y, the
// skeleton's joints, the database's frames (0 without a database), frames per second.
LMM_API uint32_t lmm_model_feature_size(const lmm_model* model);
LMM_API uint32_t lmm_model_latent_size(const lmm_model* model);
LMM_API uint32_t lmm_model_pose_size(const lmm_model* model);
LMM_API uint32_t lmm_model_joint_count(const lmm_model* model);
LMM_API uint32_t lmm_model_frame_count(const lmm_model* model);
LMM_API float lmm_model_fps(const lmm_model* model);
// 1 when the model has the network, 0 otherwise (or for a null model).
LMM_API int lmm_model_has_network(const lmm_model* model, lmm_network network);
// Joint `joint` of the skeleton: its name (valid while the model lives), its parent (-1 for the
// root; parents come before children) and its offset from the parent (3 floats, metres). Each
// output pointer may be null.
LMM_API lmm_error lmm_model_joint(const lmm_model* model, uint32_t joint, const char** name, int32_t* parent,
                                  float* offset);

// Scratch for calls on `model` with batches of up to `max_batch` rows (at least 1; larger batches
// are processed max_batch rows at a time). Free with lmm_workspace_free.
LMM_API lmm_error lmm_workspace_create(const lmm_model* model, size_t max_batch, lmm_workspace** out);
// Frees a workspace (null is a no-op).
LMM_API void lmm_workspace_free(lmm_workspace* workspace);

// y (pose_size) = Decompressor(x (feature_size), z (latent_size)).
LMM_API lmm_error lmm_decompress(const lmm_model* model, lmm_workspace* workspace, const float* x, size_t x_count,
                                 const float* z, size_t z_count, float* y, size_t y_count);
// y = the decompressed pose of database frame `frame`.
LMM_API lmm_error lmm_decompress_frame(const lmm_model* model, lmm_workspace* workspace, uint32_t frame, float* y,
                                       size_t y_count);
// `rows` rows at once, row-major: x is rows x feature_size, z rows x latent_size, y rows x pose_size.
LMM_API lmm_error lmm_decompress_batch(const lmm_model* model, lmm_workspace* workspace, size_t rows, const float* x,
                                       size_t x_count, const float* z, size_t z_count, float* y, size_t y_count);
// The database frames given, at once: y is frame_count x pose_size.
LMM_API lmm_error lmm_decompress_frames(const lmm_model* model, lmm_workspace* workspace, const uint32_t* frames,
                                        size_t frame_count, float* y, size_t y_count);
// y = frame `frame` of a raw pose database (a raw.lmm-style model with poses y stored), as
// stored: the baseline lookup (lmm::lookup_raw_frame); the workspace is not needed.
LMM_API lmm_error lmm_lookup_raw_frame(const lmm_model* model, uint32_t frame, float* y, size_t y_count);
// output = the network `network` of the model on `input`, each in the network's own units and
// sizes (lmm::evaluate_network): the compressor's pose -> latent too, which no other call runs.
LMM_API lmm_error lmm_evaluate_network(const lmm_model* model, lmm_workspace* workspace, lmm_network network,
                                       const float* input, size_t input_count, float* output, size_t output_count);
// (x_next, z_next) = Stepper(x, z): one frame on (lmm::step).
LMM_API lmm_error lmm_step(const lmm_model* model, lmm_workspace* workspace, const float* x, size_t x_count,
                           const float* z, size_t z_count, float* x_next, size_t x_next_count, float* z_next,
                           size_t z_next_count);
// (x_out, z_out) = Projector(query): the nearest database features and their latent (lmm::project).
LMM_API lmm_error lmm_project(const lmm_model* model, lmm_workspace* workspace, const float* query, size_t query_count,
                              float* x_out, size_t x_out_count, float* z_out, size_t z_out_count);
// Decodes a pose vector y (pose_size) into per-joint transforms: `local` (relative to the
// parent) and `global` (character space, by forward kinematics), each joint_count entries; either
// may be null when not wanted.
LMM_API lmm_error lmm_decode_pose(const lmm_model* model, lmm_workspace* workspace, const float* y, size_t y_count,
                                  lmm_transform* local, lmm_transform* global, size_t joint_count);

// Motion matching as a game runs it (lmm/character.h): characters driven by a pad. Basic mode
// searches a database (a search index built from a raw.lmm-style model with features x and poses
// y); learned mode runs the projector, stepper and decompressor (no index).
typedef struct lmm_search_index lmm_search_index;
typedef struct lmm_character lmm_character;

typedef enum lmm_character_mode { LMM_CHARACTER_BASIC = 0, LMM_CHARACTER_LEARNED = 1 } lmm_character_mode;

// One frame of a pad (lmm::PadInput): the movement stick (each in [-1, 1]), run and strafe held
// (0 or 1), and the facing (world x, z) while strafing.
typedef struct lmm_pad {
  float stick_x, stick_y;
  int run, strafe;
  float face_x, face_y;
} lmm_pad;

// The search index of `model`'s database features, for basic characters (float32 storage).
LMM_API lmm_error lmm_search_index_build(const lmm_model* model, lmm_search_index** out);
// Frees an index (null is a no-op); its characters must be freed first.
LMM_API void lmm_search_index_free(lmm_search_index* index);

// A character with lmm::CharacterSettings' defaults in `mode`, standing at `position` (3 floats,
// world, metres, y up; null: the origin) facing `heading` radians about +y (0: +z). `index`: basic
// mode's, built from `model` (null in learned mode). The model and the index must outlive the
// character. It holds its own scratch: tick it from one thread at a time.
LMM_API lmm_error lmm_character_create(const lmm_model* model, const lmm_search_index* index, lmm_character_mode mode,
                                       const float* position, float heading, lmm_character** out);
// Frees a character (null is a no-op).
LMM_API void lmm_character_free(lmm_character* character);
// One frame of `dt` seconds with `pad` (null: the stick at rest).
LMM_API lmm_error lmm_character_tick(lmm_character* character, const lmm_pad* pad, float dt);
// The pose shown, in world space: joint_count transforms (the model's skeleton).
LMM_API lmm_error lmm_character_pose(const lmm_character* character, lmm_transform* world, size_t joint_count);

#ifdef __cplusplus
}  // extern "C"
#endif

#endif  // LMM_LMM_C_H
