// lmm decompress MODEL --clip N --out FILE.bvh: a clip's reconstructed motion (or, with --raw,
// the original poses) as BVH, with the simulation bone as the root moving by the integrated root
// velocity, in centimetres (written by bvh_write.h, as lmm play's).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bvh_write.h"
#include "commands.h"
#include "files.h"
#include "lmm/lmm.h"
#include "measure.h"

namespace lmm::tools {
namespace {

constexpr const char* kUsage =
    "usage: lmm decompress MODEL --clip N --out FILE.bvh [--raw RAW] [--start A] [--end B]\n";

struct Options {
  std::string model, raw, out;
  long clip = -1, start = 0, end = -1;  // end -1: the clip's end
};

bool parse_frame(const std::string& s, long* out) {
  char* end = nullptr;
  *out = std::strtol(s.c_str(), &end, 10);
  return !s.empty() && *end == '\0' && *out >= 0;
}

// 0 when the arguments make Options, else the exit code (2: bad usage).
int parse(const std::vector<std::string>& args, Options* o) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    long* number = a == "--clip" ? &o->clip : a == "--start" ? &o->start : a == "--end" ? &o->end : nullptr;
    if (number && has_value) {
      if (!parse_frame(args[++i], number)) {
        std::fprintf(stderr, "lmm decompress: %s needs a non-negative integer, got '%s'\n", a.c_str(), args[i].c_str());
        return 2;
      }
    } else if ((a == "--out" || a == "--raw") && has_value) {
      (a == "--out" ? o->out : o->raw) = args[++i];
    } else if (o->model.empty() && a.rfind("--", 0) != 0) {
      o->model = a;
    } else {
      std::fprintf(stderr, "lmm decompress: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (o->model.empty() || o->out.empty() || o->clip < 0) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  if (same_file(o->out, o->model) || (!o->raw.empty() && same_file(o->out, o->raw))) {
    std::fprintf(stderr, "lmm decompress: --out %s is one of the inputs; refusing to overwrite it\n", o->out.c_str());
    return 2;
  }
  return 0;
}

// The poses to write: the model's reconstruction, or RAW's stored pose vectors.
class PoseSource {
 public:
  PoseSource(const Model& model, const Model* raw) : model_(model), raw_(raw), ws_(model), y_(model.pose_size()) {}
  Status pose(std::uint32_t frame, Pose& pose) {
    Status st = raw_ ? lookup_raw_frame(*raw_, frame, y_) : decompress_frame(model_, frame, ws_, y_);
    return st ? decode_pose(model_, y_, pose) : st;
  }

 private:
  const Model& model_;
  const Model* raw_;
  Workspace ws_;
  std::vector<float> y_;
};

// Frames [first, last) of the database as BVH into `f`; the root starts at the origin and moves
// by each frame's velocities (stored in the root's frame).
Status write_bvh(std::FILE* f, const Model& model, PoseSource& source, std::uint32_t first, std::uint32_t last) {
  const Skeleton& s = model.skeleton();
  const BvhWriter bvh(f, s, last - first);
  Pose pose(s);
  Vec3 root_pos;
  Quat root_rot;
  const float dt = 1.0f / s.fps;
  for (std::uint32_t k = first; k < last; ++k) {
    if (Status st = source.pose(k, pose); !st) return st;
    pose.local_positions[0] = root_pos;
    pose.local_rotations[0] = root_rot;
    bvh.frame(pose);
    integrate_root(root_pos, root_rot, pose.root_velocity, pose.root_angular_velocity, dt);
  }
  return Status::success();
}

}  // namespace

int command_decompress(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "%s\n"
        "Decompresses clip N of MODEL's database and writes it as BVH (centimetres, Z Y X rotation\n"
        "channels), the simulation bone as the root, moving by the integrated root velocity.\n\n"
        "  --raw RAW   write RAW's stored poses of the same frames instead (the original motion)\n"
        "  --start A   first frame, counted from the clip's start (default 0)\n"
        "  --end B     one past the last frame, counted from the clip's start (default: the clip's end)\n",
        kUsage);
    return 0;
  }
  Options o;
  if (const int code = parse(args, &o)) return code;
  std::optional<Model> model = load_model("decompress", o.model);
  if (!model) return 1;
  std::optional<Model> raw;
  if (!o.raw.empty()) {
    if (!(raw = load_model("decompress", o.raw))) return 1;
    if (!raw->database().y.present || raw->skeleton().names != model->skeleton().names ||
        raw->database().frames != model->database().frames) {
      std::fprintf(stderr, "lmm decompress: %s has no pose vectors y of %s's skeleton and frames\n", o.raw.c_str(),
                   o.model.c_str());
      return 1;
    }
  }
  const DatabaseInfo& db = model->database();
  if (static_cast<std::size_t>(o.clip) >= db.clips.size()) {
    std::fprintf(stderr, "lmm decompress: %s has %zu clips; --clip %ld is not one of them\n", o.model.c_str(),
                 db.clips.size(), o.clip);
    return 1;
  }
  const Clip& c = db.clips[static_cast<std::size_t>(o.clip)];
  const long length = long(c.end) - long(c.start);
  const long end = o.end < 0 ? length : std::min(o.end, length);
  if (o.start >= end) {
    std::fprintf(stderr, "lmm decompress: frames [%ld, %ld) are not inside clip %ld (%ld frames)\n", o.start, o.end,
                 o.clip, length);
    return 1;
  }
  const std::uint32_t first = c.start + std::uint32_t(o.start), last = c.start + std::uint32_t(end);
  PoseSource source(*model, raw ? &*raw : nullptr);
  const Status st =
      write_file_atomically(o.out, [&](std::FILE* f) { return write_bvh(f, *model, source, first, last); });
  if (!st) {
    std::fprintf(stderr, "lmm decompress: %s\n", st.message().c_str());
    return 1;
  }
  std::printf("wrote %s: clip %ld '%s' frames [%ld, %ld)%s\n", o.out.c_str(), o.clip, c.name.c_str(), o.start, end,
              raw ? " (raw poses)" : "");
  return 0;
}

}  // namespace lmm::tools
