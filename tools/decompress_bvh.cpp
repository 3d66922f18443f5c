// lmm decompress MODEL --clip N --out FILE.bvh: a clip's reconstructed motion as BVH, with the
// simulation bone as the root moving by the integrated root velocity (as the trainer's
// bvhexport.py does), in centimetres.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "lmm/lmm.h"

namespace lmm::tools {
namespace {

constexpr double kDegrees = 57.29577951308232;

// Euler angles (degrees) for BVH channel order Z Y X: R = Rz(a) Ry(b) Rx(c).
void euler_zyx(const Quat& q, double* a, double* b, double* c) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  const double m00 = 1 - 2 * (y * y + z * z), m10 = 2 * (x * y + w * z), m20 = 2 * (x * z - w * y);
  const double m21 = 2 * (y * z + w * x), m22 = 1 - 2 * (x * x + y * y);
  *b = std::asin(std::max(-1.0, std::min(1.0, -m20))) * kDegrees;
  *a = std::atan2(m10, m00) * kDegrees;
  *c = std::atan2(m21, m22) * kDegrees;
}

Quat from_rotation_vector(const Vec3& v) {
  const double angle = std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
  if (angle < 1e-9) return Quat{1, float(v.x / 2), float(v.y / 2), float(v.z / 2)};
  const double s = std::sin(angle / 2) / angle;
  return Quat{float(std::cos(angle / 2)), float(v.x * s), float(v.y * s), float(v.z * s)};
}

Quat normalised(const Quat& q) {
  const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return Quat{q.w / n, q.x / n, q.y / n, q.z / n};
}

void write_joint(std::FILE* f, const Skeleton& s, std::size_t j, int depth) {
  const std::string ind(static_cast<std::size_t>(depth), '\t');
  std::fprintf(f, "%s%s %s\n%s{\n", ind.c_str(), depth == 0 ? "ROOT" : "JOINT", s.names[j].c_str(), ind.c_str());
  std::fprintf(f, "%s\tOFFSET %.6f %.6f %.6f\n", ind.c_str(), s.offsets[3 * j] * 100.0, s.offsets[3 * j + 1] * 100.0,
               s.offsets[3 * j + 2] * 100.0);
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

int command_decompress(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "usage: lmm decompress MODEL --clip N --out FILE.bvh\n\n"
        "Decompresses clip N of MODEL's database and writes it as BVH (centimetres, Z Y X rotation\n"
        "channels), the simulation bone as the root, moving by the integrated root velocity.\n");
    return 0;
  }
  std::string path, out;
  long clip = -1;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--clip" && i + 1 < args.size()) {
      char* end = nullptr;
      clip = std::strtol(args[++i].c_str(), &end, 10);
      if (*end != '\0') clip = -2;
    } else if (args[i] == "--out" && i + 1 < args.size()) {
      out = args[++i];
    } else if (path.empty() && args[i].rfind("--", 0) != 0) {
      path = args[i];
    } else {
      std::fprintf(stderr, "lmm decompress: unexpected argument '%s'\n", args[i].c_str());
      return 2;
    }
  }
  if (path.empty() || out.empty() || clip < 0) {
    std::fprintf(stderr, "usage: lmm decompress MODEL --clip N --out FILE.bvh\n");
    return 2;
  }
  auto model = Model::load_file(path);
  if (!model) {
    std::fprintf(stderr, "lmm decompress: %s\n", model.status().message().c_str());
    return 1;
  }
  const DatabaseInfo& db = model->database();
  if (static_cast<std::size_t>(clip) >= db.clips.size()) {
    std::fprintf(stderr, "lmm decompress: %s has %zu clips; --clip %ld is not one of them\n", path.c_str(),
                 db.clips.size(), clip);
    return 1;
  }
  const Clip& c = db.clips[static_cast<std::size_t>(clip)];
  const Skeleton& s = model->skeleton();
  Workspace ws(*model);
  std::vector<float> y(model->pose_size());
  Pose pose(s);
  std::FILE* f = std::fopen(out.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "lmm decompress: cannot write %s\n", out.c_str());
    return 1;
  }
  std::fprintf(f, "HIERARCHY\n");
  write_joint(f, s, 0, 0);
  std::vector<std::size_t> order;
  depth_first(s, 0, &order);
  std::fprintf(f, "MOTION\nFrames: %u\nFrame Time: %.8f\n", c.end - c.start, 1.0 / s.fps);
  Vec3 root_pos;
  Quat root_rot;
  for (std::uint32_t k = c.start; k < c.end; ++k) {
    Status st = decompress_frame(*model, k, ws, y);
    if (st) st = decode_pose(*model, y, pose);
    if (!st) {
      std::fclose(f);
      std::remove(out.c_str());
      std::fprintf(stderr, "lmm decompress: %s\n", st.message().c_str());
      return 1;
    }
    pose.local_positions[0] = root_pos;
    pose.local_rotations[0] = root_rot;
    for (std::size_t j : order) {
      double a, b, cc;
      euler_zyx(pose.local_rotations[j], &a, &b, &cc);
      if (j <= 1) {
        const Vec3& p = pose.local_positions[j];
        std::fprintf(f, "%.6f %.6f %.6f ", p.x * 100.0, p.y * 100.0, p.z * 100.0);
      }
      std::fprintf(f, "%.6f %.6f %.6f ", a, b, cc);
    }
    std::fprintf(f, "\n");
    // Advance the root by this frame's velocities (stored in the root's frame).
    const Vec3 v = quat_rotate(root_rot, pose.root_velocity);
    const Vec3 w = quat_rotate(root_rot, pose.root_angular_velocity);
    root_pos = Vec3{root_pos.x + v.x / s.fps, root_pos.y + v.y / s.fps, root_pos.z + v.z / s.fps};
    root_rot = normalised(quat_mul(from_rotation_vector(Vec3{w.x / s.fps, w.y / s.fps, w.z / s.fps}), root_rot));
  }
  if (std::fclose(f) != 0) {
    std::fprintf(stderr, "lmm decompress: write error on %s\n", out.c_str());
    return 1;
  }
  std::printf("wrote %s: clip %ld '%s', %u frames\n", out.c_str(), clip, c.name.c_str(), c.end - c.start);
  return 0;
}

}  // namespace lmm::tools
