// Loads a model, rebuilds database frame 0's pose (or the pose of x = 0, z = 0 when the model has
// no database) and prints where each joint is in character space.
//   pose_cpp MODEL.lmm
#include <lmm/lmm.h>
#include <lmm/version.h>

#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s MODEL.lmm\n", argv[0]);
    return 2;
  }
  lmm::Result<lmm::Model> model = lmm::Model::load_file(argv[1]);
  if (!model) {
    std::fprintf(stderr, "%s\n", model.status().to_string().c_str());
    return 1;
  }
  // Once, outside the frame loop: the workspace, the pose and the pose vector.
  lmm::Workspace ws(*model);
  lmm::Pose pose(model->skeleton());
  std::vector<float> y(model->pose_size());

  lmm::Status s;
  if (model->database().has_latents()) {
    s = lmm::decompress_frame(*model, 0, ws, y);
  } else {
    std::vector<float> x(model->feature_size(), 0.0f), z(model->latent_size(), 0.0f);
    s = lmm::decompress(*model, x, z, ws, y);
  }
  if (s) s = lmm::decode_pose(*model, y, pose);
  if (!s) {
    std::fprintf(stderr, "%s\n", s.to_string().c_str());
    return 1;
  }
  std::printf("lmm %s, %s: %zu joints\n", lmm::version_string(), argv[1], pose.joint_count());
  for (std::size_t j = 0; j < pose.joint_count(); ++j) {
    const lmm::Vec3& p = pose.global_positions[j];
    std::printf("  %-16s %8.4f %8.4f %8.4f\n", model->skeleton().names[j].c_str(), double(p.x), double(p.y),
                double(p.z));
  }
  return 0;
}
