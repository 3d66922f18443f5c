/* The same as main.cpp through the C API: loads a model, rebuilds database frame 0's pose (or
 * the pose of x = 0, z = 0 when the model has no database) and prints each joint's position.
 *   pose_c MODEL.lmm */
#include <lmm/lmm_c.h>

#include <stdio.h>
#include <stdlib.h>

static int fail(const char* what, lmm_error e) {
  fprintf(stderr, "%s: %s: %s\n", what, lmm_error_name(e), lmm_last_error_message());
  return 1;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s MODEL.lmm\n", argv[0]);
    return 2;
  }
  lmm_model* model = NULL;
  lmm_error e = lmm_model_load_file(argv[1], &model);
  if (e != LMM_OK) return fail("load", e);
  lmm_workspace* ws = NULL;
  e = lmm_workspace_create(model, 1, &ws);
  if (e != LMM_OK) {
    lmm_model_free(model);
    return fail("workspace", e);
  }
  const uint32_t nx = lmm_model_feature_size(model), nz = lmm_model_latent_size(model);
  const uint32_t ny = lmm_model_pose_size(model), joints = lmm_model_joint_count(model);
  float* x = calloc(nx, sizeof(float));
  float* z = calloc(nz, sizeof(float));
  float* y = calloc(ny, sizeof(float));
  lmm_transform* global = calloc(joints, sizeof(lmm_transform));
  int status = 0;
  if (!x || !z || !y || !global) {
    fprintf(stderr, "out of memory\n");
    status = 1;
  } else {
    e = lmm_model_frame_count(model) > 0 ? lmm_decompress_frame(model, ws, 0, y, ny)
                                         : lmm_decompress(model, ws, x, nx, z, nz, y, ny);
    if (e == LMM_OK) e = lmm_decode_pose(model, ws, y, ny, NULL, global, joints);
    if (e != LMM_OK) {
      status = fail("pose", e);
    } else {
      printf("lmm %s (C), %s: %u joints\n", lmm_version(NULL, NULL, NULL), argv[1], (unsigned)joints);
      for (uint32_t j = 0; j < joints; ++j) {
        const char* name = "";
        lmm_model_joint(model, j, &name, NULL, NULL);
        printf("  %-16s %8.4f %8.4f %8.4f\n", name, global[j].position[0], global[j].position[1],
               global[j].position[2]);
      }
    }
  }
  free(x);
  free(z);
  free(y);
  free(global);
  lmm_workspace_free(ws);
  lmm_model_free(model);
  return status;
}
