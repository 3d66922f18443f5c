#include <lmm/lmm.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  auto model = lmm::Model::load_file(argv[1]);
  if (!model) {
    std::printf("%s\n", model.status().message().c_str());
    return 1;
  }
  lmm::Workspace ws(*model);
  std::vector<float> x(model->feature_size(), 0.0f), z(model->latent_size(), 0.0f), y(model->pose_size());
  const lmm::Status s = lmm::decompress(*model, x, z, ws, y);
  if (!s) {
    std::printf("%s\n", s.message().c_str());
    return 1;
  }
  std::printf("%s: ok, y[0] = %g\n", argv[1], double(y[0]));
  return 0;
}
