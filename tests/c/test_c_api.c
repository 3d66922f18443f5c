/* The C API from C11: every call, its results checked against each other and against forward
 * kinematics done here, and every error path it documents.
 * usage: test_c_api DB_MODEL STEPPER_MODEL PROJECTOR_MODEL
 *   DB_MODEL: a decompressor with a database (lmm_train random-model --frames N). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lmm/lmm_c.h"

static int failures = 0;

#define CHECK(cond)                                                          \
  do {                                                                       \
    if (!(cond)) {                                                           \
      ++failures;                                                            \
      fprintf(stderr, "%s:%d: CHECK(%s) failed (last error: %s)\n", __FILE__, \
              __LINE__, #cond, lmm_last_error_message());                    \
    }                                                                        \
  } while (0)

/* The call fails with `code` and says something that contains `needle`. */
#define CHECK_ERROR(call, code, needle)                                            \
  do {                                                                             \
    lmm_error e_ = (call);                                                         \
    if (e_ != (code) || strstr(lmm_last_error_message(), (needle)) == NULL) {     \
      ++failures;                                                                  \
      fprintf(stderr, "%s:%d: %s gave %s '%s', expected %s with '%s'\n", __FILE__, \
              __LINE__, #call, lmm_error_name(e_), lmm_last_error_message(),       \
              lmm_error_name(code), (needle));                                     \
    }                                                                              \
  } while (0)

static void* read_file(const char* path, size_t* size) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  void* p = malloc((size_t)n + 64);
  if (p && fread(p, 1, (size_t)n, f) != (size_t)n) {
    free(p);
    p = NULL;
  }
  fclose(f);
  *size = (size_t)n;
  return p;
}

/* Hamilton product and rotation of a vector, (w, x, y, z): forward kinematics by hand. */
static void qmul(const float* a, const float* b, float* out) {
  out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

static void qrot(const float* q, const float* v, float* out) {
  const float p[4] = {0.0f, v[0], v[1], v[2]};
  const float c[4] = {q[0], -q[1], -q[2], -q[3]};
  float t[4], r[4];
  qmul(q, p, t);
  qmul(t, c, r);
  out[0] = r[1];
  out[1] = r[2];
  out[2] = r[3];
}

static int all_finite(const float* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

static void test_version(void) {
  int major = -1, minor = -1, patch = -1;
  const char* s = lmm_version(&major, &minor, &patch);
  char expect[64];
  snprintf(expect, sizeof expect, "%d.%d.%d", major, minor, patch);
  CHECK(strcmp(s, expect) == 0);
  CHECK(strcmp(s, LMM_VERSION_STRING) == 0);
  CHECK(major == LMM_VERSION_MAJOR && minor == LMM_VERSION_MINOR && patch == LMM_VERSION_PATCH);
  CHECK(lmm_version(NULL, NULL, NULL) == s);
  CHECK(lmm_format_version() >= 2);
  CHECK(lmm_default_kernel_path() != NULL && strcmp(lmm_default_kernel_path(), "unknown") != 0);
  CHECK(strcmp(lmm_error_name(LMM_OK), "ok") == 0);
  CHECK(strcmp(lmm_error_name(LMM_ERROR_TRUNCATED), "truncated") == 0);
  CHECK(strcmp(lmm_error_name(LMM_ERROR_NON_FINITE), "non_finite") == 0);
  CHECK(strcmp(lmm_error_name((lmm_error)99), "unknown") == 0);
  CHECK(strcmp(lmm_error_name((lmm_error)-1), "unknown") == 0);
}

/* An engine's allocator for lmm's large buffers: counts blocks; aligned by hand over malloc. */
static size_t blocks_out = 0, blocks_taken = 0;

static void* engine_allocate(void* user, size_t bytes, size_t alignment) {
  (void)user;
  unsigned char* raw = (unsigned char*)malloc(bytes + alignment + sizeof(void*));
  if (!raw) return NULL;
  size_t base = (size_t)(raw + sizeof(void*));
  void** aligned = (void**)((base + alignment - 1) / alignment * alignment);
  aligned[-1] = raw;
  ++blocks_out;
  ++blocks_taken;
  return aligned;
}

static void engine_deallocate(void* user, void* memory, size_t bytes) {
  (void)user;
  (void)bytes;
  --blocks_out;
  free(((void**)memory)[-1]);
}

#ifndef LMM_TEST_NO_EXCEPTIONS /* see test_allocator */
static void* refusing_allocate(void* user, size_t bytes, size_t alignment) {
  (void)user;
  (void)bytes;
  (void)alignment;
  return NULL;
}
#endif

static void test_allocator(const char* path) {
  int tag = 0;
  CHECK(lmm_set_allocator(engine_allocate, engine_deallocate, &tag) == LMM_OK);
  lmm_model* m = NULL;
  lmm_workspace* ws = NULL;
  CHECK(lmm_model_load_file(path, &m) == LMM_OK);
  CHECK(lmm_workspace_create(m, 2, &ws) == LMM_OK);
  CHECK(blocks_taken >= 3 && blocks_out == blocks_taken);
  CHECK(lmm_set_allocator(NULL, NULL, NULL) == LMM_OK); /* the default again; these blocks still go back to ours */
  lmm_workspace_free(ws);
  lmm_model_free(m);
  CHECK(blocks_out == 0);
  CHECK_ERROR(lmm_set_allocator(engine_allocate, NULL, NULL), LMM_ERROR_INVALID_ARGUMENT, "both");

  /* An allocator that refuses: loading and workspaces fail with LMM_ERROR_IO, nothing crashes.
   * Not against a library built without exceptions (LMM_NO_EXCEPTIONS, as the WebAssembly one is):
   * there a container that cannot allocate ends the program, as documented. */
#ifndef LMM_TEST_NO_EXCEPTIONS
  CHECK(lmm_model_load_file(path, &m) == LMM_OK);
  CHECK(lmm_set_allocator(refusing_allocate, engine_deallocate, NULL) == LMM_OK);
  lmm_model* none = (lmm_model*)1;
  CHECK_ERROR(lmm_model_load_file(path, &none), LMM_ERROR_IO, "out of memory");
  CHECK(none == NULL);
  CHECK_ERROR(lmm_workspace_create(m, 1, &ws), LMM_ERROR_IO, "out of memory");
  CHECK(ws == NULL);
  CHECK(lmm_set_allocator(NULL, NULL, NULL) == LMM_OK);
  lmm_model_free(m);
#endif
}

static void test_loading(const char* path) {
  lmm_model* m = (lmm_model*)1;
  CHECK_ERROR(lmm_model_load_file("/nonexistent/model.lmm", &m), LMM_ERROR_IO, "/nonexistent/model.lmm");
  CHECK(m == NULL);
  CHECK_ERROR(lmm_model_load_file(NULL, &m), LMM_ERROR_INVALID_ARGUMENT, "path is null");
  CHECK_ERROR(lmm_model_load_file(path, NULL), LMM_ERROR_INVALID_ARGUMENT, "output pointer is null");
  CHECK_ERROR(lmm_model_load_memory(NULL, 10, &m), LMM_ERROR_INVALID_ARGUMENT, "bytes are null");
  CHECK_ERROR(lmm_model_load_memory(NULL, 0, &m), LMM_ERROR_TRUNCATED, "empty");
  CHECK_ERROR(lmm_model_load_borrowed(NULL, 10, &m), LMM_ERROR_INVALID_ARGUMENT, "bytes are null");

  size_t size = 0;
  unsigned char* bytes = (unsigned char*)read_file(path, &size);
  CHECK(bytes != NULL);
  if (!bytes) return;
  CHECK_ERROR(lmm_model_load_memory(bytes, 11, &m), LMM_ERROR_TRUNCATED, "too short");
  CHECK_ERROR(lmm_model_load_memory(bytes, size - 1, &m), LMM_ERROR_TRUNCATED, "truncated");
  unsigned char* wrong = (unsigned char*)malloc(size);
  memcpy(wrong, bytes, size);
  wrong[8] ^= 0xff; /* the file identifier */
  CHECK_ERROR(lmm_model_load_memory(wrong, size, &m), LMM_ERROR_WRONG_IDENTIFIER, "not an lmm model");
  free(wrong);

  CHECK_ERROR(lmm_model_load_memory_named(bytes, size - 1, "walk.lmm", &m), LMM_ERROR_TRUNCATED, "walk.lmm: truncated");
  CHECK_ERROR(lmm_model_load_memory_named(bytes, 11, NULL, &m), LMM_ERROR_TRUNCATED, "<memory>");
  CHECK(lmm_model_load_memory_named(bytes, size, "walk.lmm", &m) == LMM_OK);
  lmm_model_free(m);
  CHECK(lmm_model_load_memory(bytes, size, &m) == LMM_OK);
  CHECK(strcmp(lmm_last_error_message(), "") == 0);
  CHECK(m != NULL && lmm_model_pose_size(m) > 0);
  lmm_model_free(m);

  /* Borrowing: a 64-byte aligned copy works, one byte off is refused. */
  unsigned char* block = (unsigned char*)malloc(size + 128);
  unsigned char* aligned = block + (64 - ((size_t)block % 64)) % 64;
  memcpy(aligned, bytes, size);
  CHECK(lmm_model_load_borrowed(aligned, size, &m) == LMM_OK);
  CHECK(lmm_model_feature_size(m) > 0);
  lmm_model_free(m);
  memmove(aligned + 1, aligned, size);
  CHECK_ERROR(lmm_model_load_borrowed(aligned + 1, size, &m), LMM_ERROR_INVALID_ARGUMENT, "64-byte boundary");
  CHECK(m == NULL);
  free(block);
  free(bytes);
  lmm_model_free(NULL);
}

static void test_database_model(const char* path) {
  lmm_model* m = NULL;
  CHECK(lmm_model_load_file(path, &m) == LMM_OK);
  if (!m) return;
  const size_t nx = lmm_model_feature_size(m), nz = lmm_model_latent_size(m), ny = lmm_model_pose_size(m);
  const uint32_t joints = lmm_model_joint_count(m), frames = lmm_model_frame_count(m);
  CHECK(nx > 0 && nz > 0 && ny > 0 && joints > 1 && frames > 2);
  CHECK(lmm_model_fps(m) > 0.0f);
  CHECK(lmm_model_has_network(m, LMM_NETWORK_DECOMPRESSOR) == 1);
  CHECK(lmm_model_has_network(m, LMM_NETWORK_STEPPER) == 0);
  CHECK(lmm_model_has_network(m, (lmm_network)7) == 0);
  CHECK(lmm_model_has_network(NULL, LMM_NETWORK_DECOMPRESSOR) == 0);
  CHECK(lmm_model_feature_size(NULL) == 0 && lmm_model_frame_count(NULL) == 0 && lmm_model_fps(NULL) == 0.0f);
  CHECK(lmm_model_latent_size(NULL) == 0 && lmm_model_pose_size(NULL) == 0 && lmm_model_joint_count(NULL) == 0);

  /* The skeleton. */
  for (uint32_t j = 0; j < joints; ++j) {
    const char* name = NULL;
    int32_t parent = -2;
    float offset[3] = {NAN, NAN, NAN};
    CHECK(lmm_model_joint(m, j, &name, &parent, offset) == LMM_OK);
    CHECK(name != NULL && name[0] != '\0');
    CHECK(j == 0 ? parent == -1 : (parent >= 0 && (uint32_t)parent < j));
    CHECK(all_finite(offset, 3));
  }
  CHECK(lmm_model_joint(m, 0, NULL, NULL, NULL) == LMM_OK);
  CHECK_ERROR(lmm_model_joint(m, joints, NULL, NULL, NULL), LMM_ERROR_OUT_OF_RANGE, "past the skeleton");
  CHECK_ERROR(lmm_model_joint(NULL, 0, NULL, NULL, NULL), LMM_ERROR_INVALID_ARGUMENT, "model is null");

  /* Workspaces. */
  lmm_workspace* ws = (lmm_workspace*)1;
  CHECK_ERROR(lmm_workspace_create(NULL, 1, &ws), LMM_ERROR_INVALID_ARGUMENT, "model is null");
  CHECK(ws == NULL);
  CHECK_ERROR(lmm_workspace_create(m, 0, &ws), LMM_ERROR_INVALID_ARGUMENT, "max_batch");
  CHECK_ERROR(lmm_workspace_create(m, 1, NULL), LMM_ERROR_INVALID_ARGUMENT, "output pointer");
  CHECK(lmm_workspace_create(m, 4, &ws) == LMM_OK);
  lmm_workspace_free(NULL);

  float* x = (float*)calloc(2 * nx, sizeof(float));
  float* z = (float*)calloc(2 * nz, sizeof(float));
  float* y = (float*)calloc(4 * ny, sizeof(float));
  float* y2 = (float*)calloc(4 * ny, sizeof(float));
  for (size_t i = 0; i < 2 * nx; ++i) x[i] = 0.01f * (float)(i % 17) - 0.05f;
  for (size_t i = 0; i < 2 * nz; ++i) z[i] = 0.02f * (float)(i % 11) - 0.1f;

  /* decompress, and the batch giving the same rows. */
  CHECK(lmm_decompress(m, ws, x, nx, z, nz, y, ny) == LMM_OK);
  CHECK(lmm_decompress(m, ws, x + nx, nx, z + nz, nz, y + ny, ny) == LMM_OK);
  CHECK(all_finite(y, 2 * ny));
  CHECK(lmm_decompress_batch(m, ws, 2, x, 2 * nx, z, 2 * nz, y2, 2 * ny) == LMM_OK);
  for (size_t i = 0; i < 2 * ny; ++i) CHECK(fabsf(y[i] - y2[i]) <= 1e-4f * (1.0f + fabsf(y[i])));
  CHECK_ERROR(lmm_decompress(m, ws, x, nx - 1, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_decompress(m, ws, x, nx, z, nz, y, ny + 1), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_decompress(m, ws, NULL, nx, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "array is null");
  CHECK_ERROR(lmm_decompress(m, NULL, x, nx, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "workspace is null");
  CHECK_ERROR(lmm_decompress(NULL, ws, x, nx, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "model is null");
  x[0] = NAN;
  CHECK_ERROR(lmm_decompress(m, ws, x, nx, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "");
  x[0] = 0.0f;
  CHECK_ERROR(lmm_decompress_batch(m, ws, 3, x, 2 * nx, z, 2 * nz, y2, 2 * ny), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_decompress_batch(m, ws, 2, x, 2 * nx, NULL, 2 * nz, y2, 2 * ny), LMM_ERROR_INVALID_ARGUMENT,
              "array is null");

  /* Database frames: one at a time and together agree. */
  const uint32_t picks[3] = {0, frames - 1, frames / 2};
  CHECK(lmm_decompress_frames(m, ws, picks, 3, y2, 3 * ny) == LMM_OK);
  for (int k = 0; k < 3; ++k) {
    CHECK(lmm_decompress_frame(m, ws, picks[k], y, ny) == LMM_OK);
    for (size_t i = 0; i < ny; ++i) CHECK(fabsf(y[i] - y2[(size_t)k * ny + i]) <= 1e-4f * (1.0f + fabsf(y[i])));
  }
  CHECK_ERROR(lmm_decompress_frame(m, ws, frames, y, ny), LMM_ERROR_OUT_OF_RANGE, "");
  CHECK_ERROR(lmm_decompress_frame(m, ws, 0, NULL, ny), LMM_ERROR_INVALID_ARGUMENT, "y is null");
  CHECK_ERROR(lmm_decompress_frames(m, ws, picks, 3, y2, 2 * ny), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_decompress_frames(m, ws, NULL, 3, y2, 3 * ny), LMM_ERROR_INVALID_ARGUMENT, "array is null");

  /* The raw lookup (this model stores y too), and a network through evaluate_network: the
   * decompressor on (x, z) is lmm_decompress. */
  CHECK(lmm_lookup_raw_frame(m, frames - 1, y, ny) == LMM_OK);
  CHECK(all_finite(y, ny));
  CHECK(lmm_lookup_raw_frame(m, frames - 1, y2, ny) == LMM_OK && memcmp(y, y2, ny * sizeof(float)) == 0);
  CHECK_ERROR(lmm_lookup_raw_frame(m, frames, y, ny), LMM_ERROR_OUT_OF_RANGE, "");
  CHECK_ERROR(lmm_lookup_raw_frame(m, 0, y, ny - 1), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_lookup_raw_frame(m, 0, NULL, ny), LMM_ERROR_INVALID_ARGUMENT, "y is null");
  CHECK_ERROR(lmm_lookup_raw_frame(NULL, 0, y, ny), LMM_ERROR_INVALID_ARGUMENT, "model is null");
  {
    float* xz = (float*)calloc(nx + nz, sizeof(float));
    memcpy(xz, x, nx * sizeof(float));
    memcpy(xz + nx, z, nz * sizeof(float));
    CHECK(lmm_decompress(m, ws, x, nx, z, nz, y, ny) == LMM_OK);
    CHECK(lmm_evaluate_network(m, ws, LMM_NETWORK_DECOMPRESSOR, xz, nx + nz, y2, ny) == LMM_OK);
    for (size_t i = 0; i < ny; ++i) CHECK(fabsf(y[i] - y2[i]) <= 1e-5f * (1.0f + fabsf(y[i])));
    CHECK_ERROR(lmm_evaluate_network(m, ws, LMM_NETWORK_DECOMPRESSOR, xz, nx + nz - 1, y2, ny),
                LMM_ERROR_INVALID_ARGUMENT, "");
    CHECK_ERROR(lmm_evaluate_network(m, ws, (lmm_network)9, xz, nx + nz, y2, ny), LMM_ERROR_INVALID_ARGUMENT,
                "unknown network");
    CHECK_ERROR(lmm_evaluate_network(m, ws, LMM_NETWORK_STEPPER, xz, nx + nz, y2, nx + nz), LMM_ERROR_MISSING_DATA,
                "");
    CHECK_ERROR(lmm_evaluate_network(m, NULL, LMM_NETWORK_DECOMPRESSOR, xz, nx + nz, y2, ny),
                LMM_ERROR_INVALID_ARGUMENT, "workspace is null");
    free(xz);
  }

  /* Decoding: local and global transforms, global checked by forward kinematics here. */
  lmm_transform* local = (lmm_transform*)calloc(joints, sizeof(lmm_transform));
  lmm_transform* global = (lmm_transform*)calloc(joints, sizeof(lmm_transform));
  CHECK(lmm_decompress_frame(m, ws, 1, y, ny) == LMM_OK);
  CHECK(lmm_decode_pose(m, ws, y, ny, local, global, joints) == LMM_OK);
  for (uint32_t j = 0; j < joints; ++j) {
    const float* q = global[j].rotation;
    CHECK(fabsf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1.0f) < 1e-4f);
    int32_t parent = -1;
    CHECK(lmm_model_joint(m, j, NULL, &parent, NULL) == LMM_OK);
    if (parent < 0) {
      for (int k = 0; k < 4; ++k) CHECK(fabsf(global[j].rotation[k] - local[j].rotation[k]) < 1e-6f);
      continue;
    }
    float r[4], p[3];
    qmul(global[parent].rotation, local[j].rotation, r);
    qrot(global[parent].rotation, local[j].position, p);
    for (int k = 0; k < 4; ++k) CHECK(fabsf(r[k] - global[j].rotation[k]) < 1e-4f);
    for (int k = 0; k < 3; ++k) CHECK(fabsf(p[k] + global[parent].position[k] - global[j].position[k]) < 1e-4f);
  }
  CHECK(lmm_decode_pose(m, ws, y, ny, NULL, global, joints) == LMM_OK);
  CHECK(lmm_decode_pose(m, ws, y, ny, NULL, NULL, 0) == LMM_OK);
  CHECK_ERROR(lmm_decode_pose(m, ws, y, ny, local, NULL, joints - 1), LMM_ERROR_INVALID_ARGUMENT, "joint_count");
  CHECK_ERROR(lmm_decode_pose(m, ws, y, ny - 1, local, NULL, joints), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_decode_pose(m, ws, NULL, ny, local, NULL, joints), LMM_ERROR_INVALID_ARGUMENT, "y is null");

  /* This model has no stepper nor projector. */
  CHECK_ERROR(lmm_step(m, ws, x, nx, z, nz, x + nx, nx, z + nz, nz), LMM_ERROR_MISSING_DATA, "stepper");
  CHECK_ERROR(lmm_project(m, ws, x, nx, x + nx, nx, z, nz), LMM_ERROR_MISSING_DATA, "projector");

  /* A workspace works only with the model it was made for. */
  lmm_model* other = NULL;
  CHECK(lmm_model_load_file(path, &other) == LMM_OK);
  CHECK_ERROR(lmm_decompress(other, ws, x, nx, z, nz, y, ny), LMM_ERROR_INVALID_ARGUMENT, "another model");
  lmm_model_free(other);

  free(local);
  free(global);
  free(x);
  free(z);
  free(y);
  free(y2);
  lmm_workspace_free(ws);
  lmm_model_free(m);
}

static void test_stepper_projector(const char* stepper_path, const char* projector_path) {
  lmm_model* s = NULL;
  lmm_model* p = NULL;
  CHECK(lmm_model_load_file(stepper_path, &s) == LMM_OK);
  CHECK(lmm_model_load_file(projector_path, &p) == LMM_OK);
  if (!s || !p) return;
  CHECK(lmm_model_has_network(s, LMM_NETWORK_STEPPER) == 1);
  CHECK(lmm_model_has_network(p, LMM_NETWORK_PROJECTOR) == 1);
  lmm_workspace* ws = NULL;
  CHECK(lmm_workspace_create(s, 1, &ws) == LMM_OK);
  const uint32_t nx = lmm_model_feature_size(s), nz = lmm_model_latent_size(s);
  float x[256] = {0}, z[256] = {0}, xn[256], zn[256], xn2[256], zn2[256];
  for (uint32_t i = 0; i < nx; ++i) x[i] = 0.03f * (float)i - 0.2f;
  for (uint32_t i = 0; i < nz; ++i) z[i] = 0.1f - 0.02f * (float)i;
  CHECK(lmm_step(s, ws, x, nx, z, nz, xn, nx, zn, nz) == LMM_OK);
  CHECK(lmm_step(s, ws, x, nx, z, nz, xn2, nx, zn2, nz) == LMM_OK);
  CHECK(all_finite(xn, nx) && all_finite(zn, nz));
  CHECK(memcmp(xn, xn2, nx * sizeof(float)) == 0 && memcmp(zn, zn2, nz * sizeof(float)) == 0);
  CHECK_ERROR(lmm_step(s, ws, x, nx, z, nz, xn, nx, zn, nz - 1), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_step(s, ws, x, nx, z, nz, NULL, nx, zn, nz), LMM_ERROR_INVALID_ARGUMENT, "array is null");
  lmm_workspace_free(ws);

  CHECK(lmm_workspace_create(p, 1, &ws) == LMM_OK);
  const uint32_t px = lmm_model_feature_size(p), pz = lmm_model_latent_size(p);
  CHECK(lmm_project(p, ws, x, px, xn, px, zn, pz) == LMM_OK);
  CHECK(all_finite(xn, px) && all_finite(zn, pz));
  CHECK_ERROR(lmm_project(p, ws, x, px - 1, xn, px, zn, pz), LMM_ERROR_INVALID_ARGUMENT, "");
  CHECK_ERROR(lmm_project(p, ws, NULL, px, xn, px, zn, pz), LMM_ERROR_INVALID_ARGUMENT, "array is null");
  CHECK_ERROR(lmm_decompress_frame(p, ws, 0, xn, 1), LMM_ERROR_MISSING_DATA, "no decompressor");
  lmm_workspace_free(ws);
  lmm_model_free(s);
  lmm_model_free(p);
}

static void test_characters(const char* db_path) {
  lmm_model* m = NULL;
  CHECK(lmm_model_load_file(db_path, &m) == LMM_OK);
  if (!m) return;
  lmm_search_index* index = (lmm_search_index*)1;
  CHECK_ERROR(lmm_search_index_build(NULL, &index), LMM_ERROR_INVALID_ARGUMENT, "model is null");
  CHECK(index == NULL);
  CHECK(lmm_search_index_build(m, &index) == LMM_OK);
  lmm_character* c = (lmm_character*)1;
  const float start[3] = {1.0f, 0.0f, -2.0f};
  CHECK_ERROR(lmm_character_create(m, NULL, LMM_CHARACTER_BASIC, start, 0.0f, &c), LMM_ERROR_INVALID_ARGUMENT,
              "needs a search index");
  CHECK(c == NULL);
  CHECK_ERROR(lmm_character_create(m, NULL, LMM_CHARACTER_LEARNED, start, 0.0f, &c), LMM_ERROR_MISSING_DATA,
              "stepper");
  CHECK_ERROR(lmm_character_create(m, index, (lmm_character_mode)5, start, 0.0f, &c), LMM_ERROR_INVALID_ARGUMENT,
              "unknown mode");
  lmm_model* other = NULL;
  CHECK(lmm_model_load_file(db_path, &other) == LMM_OK);
  CHECK_ERROR(lmm_character_create(other, index, LMM_CHARACTER_BASIC, start, 0.0f, &c), LMM_ERROR_INVALID_ARGUMENT,
              "another model");
  lmm_model_free(other);
  CHECK(lmm_character_create(m, index, LMM_CHARACTER_BASIC, start, 0.0f, &c) == LMM_OK);
  const uint32_t joints = lmm_model_joint_count(m);
  lmm_transform* world = (lmm_transform*)calloc(joints, sizeof(lmm_transform));
  const lmm_pad forward = {0.0f, 1.0f, 0, 0, 0.0f, 1.0f};
  for (int frame = 0; frame < 30; ++frame) CHECK(lmm_character_tick(c, frame < 10 ? NULL : &forward, 1.0f / 60) == LMM_OK);
  CHECK(lmm_character_pose(c, world, joints) == LMM_OK);
  for (uint32_t j = 0; j < joints; ++j) {
    CHECK(all_finite(world[j].rotation, 4) && all_finite(world[j].position, 3));
    const float* q = world[j].rotation;
    CHECK(fabsf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1.0f) < 1e-3f);
  }
  /* The character stands where it was put (its root near the start, in world space). */
  CHECK(fabsf(world[0].position[0] - start[0]) < 2.0f && fabsf(world[0].position[2] - start[2]) < 2.0f);
  CHECK_ERROR(lmm_character_pose(c, world, joints + 1), LMM_ERROR_INVALID_ARGUMENT, "joint_count");
  CHECK_ERROR(lmm_character_pose(c, NULL, joints), LMM_ERROR_INVALID_ARGUMENT, "array is null");
  CHECK_ERROR(lmm_character_pose(NULL, world, joints), LMM_ERROR_INVALID_ARGUMENT, "character is null");
  CHECK_ERROR(lmm_character_tick(NULL, &forward, 0.1f), LMM_ERROR_INVALID_ARGUMENT, "character is null");
  CHECK(lmm_character_tick(c, &forward, NAN) != LMM_OK);
  free(world);
  lmm_character_free(c);
  lmm_character_free(NULL);
  lmm_search_index_free(index);
  lmm_search_index_free(NULL);
  lmm_model_free(m);
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s DB_MODEL STEPPER_MODEL PROJECTOR_MODEL\n", argv[0]);
    return 2;
  }
  test_version();
  test_loading(argv[1]);
  test_database_model(argv[1]);
  test_stepper_projector(argv[2], argv[3]);
  test_allocator(argv[1]);
  test_characters(argv[1]);
  if (failures) {
    fprintf(stderr, "%d checks failed\n", failures);
    return 1;
  }
  printf("C API: all checks passed\n");
  return 0;
}
