/* The time per pose through the C API, one program for every target: built natively against the
 * library (LMM_ARCH picks the kernel path) and with emscripten for node (wasm/CMakeLists.txt), so
 * that the native and the WebAssembly numbers come from the same calls on the same model and
 * frames. ./run cross wasm prints them side by side. A pose is one call that makes a pose vector y
 * and lmm_decode_pose to global (character-space) transforms:
 *   frame    lmm_decompress_frame of database frame f (f = 0, 1, ... round the database)
 *   raw      lmm_lookup_raw_frame of frame f (a database that stores y)
 *   network  lmm_decompress(x, z) of the rows of --inputs IN.f32 (x then z per row), in turn
 * Each case runs untimed for 0.3 s at least (the warm-up), then `repeats` times `iterations` poses;
 * it prints the median and the fastest repeat in microseconds per pose:
 *   pose_time CASE PATH MEDIAN_US MIN_US
 * usage: pose_time MODEL [--inputs IN.f32] [--iterations N] [--repeats R] */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lmm/lmm_c.h"

typedef struct Bench {
  lmm_model* model;
  lmm_workspace* ws;
  const float* inputs; /* rows of x then z, for the network case */
  size_t rows, nx, nz, ny;
  uint32_t frames, joints;
  float* y;
  lmm_transform* global;
  double sink; /* read after the loop: the results are used */
} Bench;

typedef lmm_error (*PoseFn)(Bench* b, size_t i);

static lmm_error pose_frame(Bench* b, size_t i) {
  lmm_error e = lmm_decompress_frame(b->model, b->ws, (uint32_t)(i % b->frames), b->y, b->ny);
  return e ? e : lmm_decode_pose(b->model, b->ws, b->y, b->ny, NULL, b->global, b->joints);
}

static lmm_error pose_raw(Bench* b, size_t i) {
  lmm_error e = lmm_lookup_raw_frame(b->model, (uint32_t)(i % b->frames), b->y, b->ny);
  return e ? e : lmm_decode_pose(b->model, b->ws, b->y, b->ny, NULL, b->global, b->joints);
}

static lmm_error pose_network(Bench* b, size_t i) {
  const float* row = b->inputs + (i % b->rows) * (b->nx + b->nz);
  lmm_error e = lmm_decompress(b->model, b->ws, row, b->nx, row + b->nx, b->nz, b->y, b->ny);
  return e ? e : lmm_decode_pose(b->model, b->ws, b->y, b->ny, NULL, b->global, b->joints);
}

static double now_us(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

static int compare_doubles(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

/* One repeat: the time per pose in microseconds, or a negative number after printing why a call failed. */
static double repeat(Bench* b, const char* name, PoseFn pose, size_t iterations) {
  const double start = now_us();
  for (size_t i = 0; i < iterations; ++i) {
    if (pose(b, i) != LMM_OK) {
      fprintf(stderr, "pose_time: %s: %s\n", name, lmm_last_error_message());
      return -1.0;
    }
  }
  const double elapsed = now_us() - start;
  b->sink += b->global[b->joints - 1].position[0];
  return elapsed / (double)iterations;
}

/* 0, or 1 after printing why a call failed. */
static int run(Bench* b, const char* name, PoseFn pose, size_t iterations, int repeats) {
  /* Warm-up: whole repeats for at least kWarmUpUs (a JIT such as node's compiles the module's hot
   * functions again, optimised, after a while). */
  const double kWarmUpUs = 300000.0, warm_start = now_us();
  do {
    if (repeat(b, name, pose, iterations) < 0.0) return 1;
  } while (now_us() - warm_start < kWarmUpUs);
  double per_pose[64];
  for (int r = 0; r < repeats; ++r)
    if ((per_pose[r] = repeat(b, name, pose, iterations)) < 0.0) return 1;
  qsort(per_pose, (size_t)repeats, sizeof per_pose[0], compare_doubles);
  printf("pose_time %s %s %.3f %.3f\n", name, lmm_default_kernel_path(), per_pose[repeats / 2], per_pose[0]);
  return 0;
}

static float* read_floats(const char* path, size_t* count) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  const long bytes = ftell(f);
  fseek(f, 0, SEEK_SET);
  float* v = bytes > 0 ? (float*)malloc((size_t)bytes) : NULL;
  if (v && fread(v, 1, (size_t)bytes, f) != (size_t)bytes) {
    free(v);
    v = NULL;
  }
  fclose(f);
  *count = v ? (size_t)bytes / sizeof(float) : 0;
  return v;
}

int main(int argc, char** argv) {
  const char *model_path = NULL, *inputs_path = NULL;
  size_t iterations = 2000;
  int repeats = 7;
  for (int a = 1; a < argc; ++a) {
    if (strcmp(argv[a], "--inputs") == 0 && a + 1 < argc) {
      inputs_path = argv[++a];
    } else if (strcmp(argv[a], "--iterations") == 0 && a + 1 < argc) {
      iterations = (size_t)strtoul(argv[++a], NULL, 10);
    } else if (strcmp(argv[a], "--repeats") == 0 && a + 1 < argc) {
      repeats = atoi(argv[++a]);
    } else if (!model_path && argv[a][0] != '-') {
      model_path = argv[a];
    } else {
      model_path = NULL;
      break;
    }
  }
  if (!model_path || iterations == 0 || repeats < 1 || repeats > 64) {
    fprintf(stderr, "usage: pose_time MODEL [--inputs IN.f32] [--iterations N] [--repeats R (1-64)]\n");
    return 2;
  }
  Bench b;
  memset(&b, 0, sizeof b);
  if (lmm_model_load_file(model_path, &b.model) != LMM_OK || lmm_workspace_create(b.model, 1, &b.ws) != LMM_OK) {
    fprintf(stderr, "pose_time: %s\n", lmm_last_error_message());
    return 1;
  }
  b.nx = lmm_model_feature_size(b.model);
  b.nz = lmm_model_latent_size(b.model);
  b.ny = lmm_model_pose_size(b.model);
  b.frames = lmm_model_frame_count(b.model);
  b.joints = lmm_model_joint_count(b.model);
  b.y = (float*)calloc(b.ny, sizeof(float));
  b.global = (lmm_transform*)calloc(b.joints, sizeof(lmm_transform));
  int failed = 0, cases = 0;
  const int decompressor = lmm_model_has_network(b.model, LMM_NETWORK_DECOMPRESSOR);
  if (b.frames > 0 && decompressor) {
    failed |= run(&b, "frame", pose_frame, iterations, repeats);
    ++cases;
  }
  if (b.frames > 0 && lmm_lookup_raw_frame(b.model, 0, b.y, b.ny) == LMM_OK) {
    failed |= run(&b, "raw", pose_raw, iterations, repeats);
    ++cases;
  }
  if (inputs_path) {
    size_t count = 0;
    float* inputs = read_floats(inputs_path, &count);
    b.inputs = inputs;
    b.rows = count / (b.nx + b.nz);
    if (!inputs || !decompressor || b.rows == 0 || count % (b.nx + b.nz) != 0) {
      fprintf(stderr, "pose_time: %s: not rows of %zu + %zu floats for a decompressor\n", inputs_path, b.nx, b.nz);
      failed = 1;
    } else {
      failed |= run(&b, "network", pose_network, iterations, repeats);
      ++cases;
    }
    free(inputs);
  }
  if (cases == 0 && !failed) {
    fprintf(stderr, "pose_time: %s has no database to time (give --inputs for its network)\n", model_path);
    failed = 1;
  }
  fprintf(stderr, "pose_time: checksum %g\n", b.sink);
  free(b.y);
  free(b.global);
  lmm_workspace_free(b.ws);
  lmm_model_free(b.model);
  return failed;
}
