#include "bvh_write.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "measure.h"

namespace lmm::tools {
namespace {

constexpr double kCentimetres = 100.0;  // BVH viewers expect centimetres

// Euler angles (degrees) for BVH channel order Z Y X: R = Rz(a) Ry(b) Rx(c).
void euler_zyx(const Quat& q, double* a, double* b, double* c) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  const double m00 = 1 - 2 * (y * y + z * z), m10 = 2 * (x * y + w * z), m20 = 2 * (x * z - w * y);
  const double m21 = 2 * (y * z + w * x), m22 = 1 - 2 * (x * x + y * y);
  *b = std::asin(std::max(-1.0, std::min(1.0, -m20))) * kDegreesPerRadian;
  *a = std::atan2(m10, m00) * kDegreesPerRadian;
  *c = std::atan2(m21, m22) * kDegreesPerRadian;
}

// Indentation stops deepening here: a chain of thousands of joints would otherwise make the
// header grow with the square of the joint count (readers ignore the whitespace).
constexpr int kMaxIndent = 16;

void write_joint(std::FILE* f, const Skeleton& s, std::size_t j, int depth) {
  const std::string ind(static_cast<std::size_t>(std::min(depth, kMaxIndent)), '\t');
  std::fprintf(f, "%s%s %s\n%s{\n", ind.c_str(), depth == 0 ? "ROOT" : "JOINT", s.names[j].c_str(), ind.c_str());
  std::fprintf(f, "%s\tOFFSET %.6f %.6f %.6f\n", ind.c_str(), s.offsets[3 * j] * kCentimetres,
               s.offsets[3 * j + 1] * kCentimetres, s.offsets[3 * j + 2] * kCentimetres);
  if (j <= 1) {
    std::fprintf(f, "%s\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n", ind.c_str());
  } else {
    std::fprintf(f, "%s\tCHANNELS 3 Zrotation Yrotation Xrotation\n", ind.c_str());
  }
  bool leaf = true;
  for (std::size_t c = j + 1; c < s.joint_count(); ++c) {
    if (s.parents[c] == static_cast<int>(j)) {
      leaf = false;
      write_joint(f, s, c, depth + 1);
    }
  }
  if (leaf)
    std::fprintf(f, "%s\tEnd Site\n%s\t{\n%s\t\tOFFSET 0 0 0\n%s\t}\n", ind.c_str(), ind.c_str(), ind.c_str(),
                 ind.c_str());
  std::fprintf(f, "%s}\n", ind.c_str());
}

void depth_first(const Skeleton& s, std::size_t j, std::vector<std::size_t>* order) {
  order->push_back(j);
  for (std::size_t c = j + 1; c < s.joint_count(); ++c)
    if (s.parents[c] == static_cast<int>(j)) depth_first(s, c, order);
}

}  // namespace

BvhWriter::BvhWriter(std::FILE* f, const Skeleton& skeleton, std::size_t frames) : f_(f) {
  std::fprintf(f, "HIERARCHY\n");
  write_joint(f, skeleton, 0, 0);
  depth_first(skeleton, 0, &order_);
  std::fprintf(f, "MOTION\nFrames: %zu\nFrame Time: %.8f\n", frames, 1.0 / skeleton.fps);
}

void BvhWriter::frame(const Pose& pose) const {
  std::FILE* f = f_;
  for (std::size_t j : order_) {
    double a, b, c;
    euler_zyx(pose.local_rotations[j], &a, &b, &c);
    if (j <= 1) {
      const Vec3& p = pose.local_positions[j];
      std::fprintf(f, "%.6f %.6f %.6f ", p.x * kCentimetres, p.y * kCentimetres, p.z * kCentimetres);
    }
    std::fprintf(f, "%.6f %.6f %.6f ", a, b, c);
  }
  std::fprintf(f, "\n");
}

}  // namespace lmm::tools
