// lmm compare MODEL RAW: decompress every frame in C++, decode both poses, and report the same
// figures as the trainer's `evaluate --json` (train/lmm_train/evaluate.py), so the two can be
// checked against each other.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "json.h"
#include "lmm/lmm.h"

namespace lmm::tools {
namespace {

// "int8", or per layer joined by '+' when the layers differ ("float32+int8"), as the trainer's
// evaluate says it.
std::string weights_dtype(const lmm::NetworkInfo& net) {
  std::string all;
  bool same = true;
  for (const lmm::LayerInfo& l : net.layers) {
    same = same && l.dtype == net.layers.front().dtype;
    all += (all.empty() ? "" : "+") + std::string(lmm::dtype_name(l.dtype));
  }
  return same ? lmm::dtype_name(net.layers.front().dtype) : all;
}

// numpy.percentile's default (linear interpolation between closest ranks).
double percentile(std::vector<float> v, double p) {
  if (v.empty()) return 0.0;
  const double rank = p / 100.0 * double(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double a = v[lo];
  double b = a;
  if (hi != lo) b = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(lo) + 1, v.end());
  return a + (b - a) * (rank - double(lo));
}

double rows_bytes(const TensorInfo& t) { return t.present ? double(t.bytes) : 0.0; }

// --worst N: a non-negative decimal integer, nothing else (strtoul would take "-1" as huge).
bool parse_count(const std::string& s, std::size_t* out) {
  if (s.empty() || s.size() > 9) return false;
  std::size_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::size_t>(c - '0');
  }
  *out = v;
  return true;
}

constexpr const char* kUsage = "usage: lmm compare MODEL RAW [--json] [--worst N]\n";

}  // namespace

int command_compare(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "%s\n"
        "Decompresses every frame of MODEL's database, decodes it and the raw pose vectors of RAW\n"
        "with forward kinematics, and prints the joint errors (cm: mean, p95, p99, p99.9, max), the\n"
        "rotation error (degrees), each joint's errors, the bytes and the compression ratio, as\n"
        "'lmm_train evaluate' does.\n\n"
        "  --json      one JSON object instead of text (the keys of 'lmm_train evaluate --json')\n"
        "  --worst N   also the N frames of largest joint error and each clip's max and p99.9\n"
        "              (default 0: none)\n",
        kUsage);
    return 0;
  }
  std::vector<std::string> files;
  bool json = false;
  std::size_t worst = 0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--worst") {
      if (i + 1 >= args.size() || !parse_count(args[i + 1], &worst)) {
        std::fprintf(stderr, "lmm compare: --worst needs a non-negative integer, got '%s'\n",
                     i + 1 < args.size() ? args[i + 1].c_str() : "");
        return 2;
      }
      ++i;
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "lmm compare: unknown option '%s'\n", a.c_str());
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  auto model = Model::load_file(files[0]);
  if (!model) {
    std::fprintf(stderr, "lmm compare: %s\n", model.status().message().c_str());
    return 1;
  }
  auto raw = Model::load_file(files[1]);
  if (!raw) {
    std::fprintf(stderr, "lmm compare: %s\n", raw.status().message().c_str());
    return 1;
  }
  const DatabaseInfo& db = model->database();
  const DatabaseInfo& rdb = raw->database();
  if (!rdb.y.present) {
    std::fprintf(stderr, "lmm compare: %s has no pose vectors y (is it a raw.lmm?)\n", files[1].c_str());
    return 1;
  }
  if (model->skeleton().names != raw->skeleton().names || model->pose_size() != raw->pose_size()) {
    std::fprintf(stderr, "lmm compare: %s and %s have different skeletons or pose layouts\n", files[0].c_str(),
                 files[1].c_str());
    return 1;
  }
  if (db.frames != rdb.frames) {
    std::fprintf(stderr, "lmm compare: %s has %u frames, %s %u\n", files[0].c_str(), db.frames, files[1].c_str(),
                 rdb.frames);
    return 1;
  }
  const std::size_t joints = model->skeleton().joint_count();
  // Every figure below is a mean or a percentile over (frame, joint): with no frames or no joint
  // but the simulation bone there is nothing to measure.
  if (db.frames == 0) {
    std::fprintf(stderr, "lmm compare: %s has no database frames: nothing to compare\n", files[0].c_str());
    return 1;
  }
  if (joints < 2) {
    std::fprintf(stderr, "lmm compare: %s has no joints besides the simulation bone: nothing to compare\n",
                 files[0].c_str());
    return 1;
  }
  const NetworkInfo* net = model->network(NetworkRole::Decompressor);
  if (!net) {
    std::fprintf(stderr, "lmm compare: %s has no decompressor\n", files[0].c_str());
    return 1;
  }

  const std::size_t batch = 256, ys = model->pose_size(), nj = joints - 1;
  const std::vector<std::string>& names = model->skeleton().names;
  Workspace ws(*model, batch);
  std::vector<float> y(batch * ys), y_raw(ys);
  std::vector<std::uint32_t> frames(batch);
  Pose pose(model->skeleton()), truth(raw->skeleton());
  // Frame-major [frame][joint 1..J-1], as the trainer's [frames, J-1] arrays.
  std::vector<float> pos_err, rot_err, frame_max;
  std::vector<std::size_t> frame_joint;  // 1..J-1: the joint of each frame's largest error
  pos_err.reserve(std::size_t(db.frames) * nj);
  rot_err.reserve(std::size_t(db.frames) * nj);
  frame_max.reserve(db.frames);
  frame_joint.reserve(db.frames);
  double frame_max_sum = 0.0;
  double seconds = 0.0;
  for (std::uint32_t start = 0; start < db.frames; start += batch) {
    const std::size_t n = std::min<std::size_t>(batch, db.frames - start);
    for (std::size_t i = 0; i < n; ++i) frames[i] = start + static_cast<std::uint32_t>(i);
    const auto t0 = std::chrono::steady_clock::now();
    Status st =
        decompress_frames(*model, Span<const std::uint32_t>(frames.data(), n), ws, Span<float>(y.data(), n * ys));
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!st) {
      std::fprintf(stderr, "lmm compare: %s\n", st.message().c_str());
      return 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!(st = lookup_raw_frame(*raw, frames[i], y_raw)) || !(st = decode_pose(*raw, y_raw, truth)) ||
          !(st = decode_pose(*model, Span<const float>(y.data() + i * ys, ys), pose))) {
        std::fprintf(stderr, "lmm compare: %s\n", st.message().c_str());
        return 1;
      }
      float fmax = 0.0f;
      std::size_t fjoint = 1;
      for (std::size_t j = 1; j < joints; ++j) {
        const Vec3& a = pose.global_positions[j];
        const Vec3& b = truth.global_positions[j];
        const double dx = double(a.x) - b.x, dy = double(a.y) - b.y, dz = double(a.z) - b.z;
        const float e = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz) * 100.0);
        pos_err.push_back(e);
        // Strictly greater: the first joint wins a tie, as numpy's argmax.
        if (j == 1 || e > fmax) {
          fmax = e;
          fjoint = j;
        }
        const Quat& p = pose.global_rotations[j];
        const Quat& q = truth.global_rotations[j];
        const double d = std::fabs(double(p.w) * q.w + double(p.x) * q.x + double(p.y) * q.y + double(p.z) * q.z);
        rot_err.push_back(static_cast<float>(2.0 * std::acos(std::min(1.0, d)) * 57.29577951308232));
      }
      frame_max.push_back(fmax);
      frame_joint.push_back(fjoint);
      frame_max_sum += fmax;
    }
  }
  double pos_sum = 0.0, rot_sum = 0.0;
  for (float e : pos_err) pos_sum += e;
  for (float e : rot_err) rot_sum += e;
  const double pos_mean = pos_sum / double(pos_err.size()), rot_mean = rot_sum / double(rot_err.size());
  const double p95 = percentile(pos_err, 95), p99 = percentile(pos_err, 99), p999 = percentile(pos_err, 99.9);
  const double pos_max = *std::max_element(frame_max.begin(), frame_max.end());
  const double rot_p99 = percentile(rot_err, 99);
  const double raw_bytes = rows_bytes(rdb.x) + rows_bytes(rdb.y);
  const double database_bytes = rows_bytes(db.x) + rows_bytes(db.z);
  const double compressed = double(net->parameter_bytes) + database_bytes;

  struct JointStats {
    double mean_cm, p99_cm, max_cm, mean_deg, p99_deg;
  };
  std::vector<JointStats> per_joint(nj);
  {
    std::vector<float> pc(db.frames), rc(db.frames);
    for (std::size_t j = 0; j < nj; ++j) {
      double ps = 0.0, rs = 0.0, pm = 0.0;
      for (std::size_t f = 0; f < db.frames; ++f) {
        pc[f] = pos_err[f * nj + j];
        rc[f] = rot_err[f * nj + j];
        ps += pc[f];
        rs += rc[f];
        pm = std::max(pm, double(pc[f]));
      }
      per_joint[j] = {ps / db.frames, percentile(pc, 99), pm, rs / db.frames, percentile(rc, 99)};
    }
  }

  struct WorstFrame {
    std::string clip;
    std::size_t frame, database_frame, joint;
    double error_cm;
  };
  struct ClipStats {
    std::string clip;
    std::size_t frames;
    double max_cm, p999_cm;
  };
  std::vector<WorstFrame> worst_frames;
  std::vector<ClipStats> per_clip;
  if (worst > 0) {
    // Each frame's clip; where clips overlap (the validator does not forbid it) the later one
    // wins, as the trainer's evaluate assigns them.
    std::vector<long> clip_of(db.frames, -1);
    for (std::size_t c = 0; c < db.clips.size(); ++c)
      for (std::uint32_t f = db.clips[c].start; f < db.clips[c].end && f < db.frames; ++f) clip_of[f] = long(c);
    std::vector<std::size_t> order(db.frames);
    for (std::size_t f = 0; f < order.size(); ++f) order[f] = f;
    // Stable: equal errors keep frame order, as numpy's argsort(kind="stable") of -max.
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return frame_max[a] > frame_max[b]; });
    for (std::size_t k = 0; k < std::min<std::size_t>(worst, order.size()); ++k) {
      const std::size_t f = order[k];
      const long c = clip_of[f];
      const Clip* clip = c >= 0 ? &db.clips[std::size_t(c)] : nullptr;
      worst_frames.push_back(
          {clip ? clip->name : std::string(), clip ? f - clip->start : f, f, frame_joint[f], double(frame_max[f])});
    }
    for (const Clip& c : db.clips) {
      const std::uint32_t s = std::min(c.start, db.frames), e = std::min(c.end, db.frames);
      ClipStats cs{c.name, e > s ? e - s : 0, 0.0, 0.0};
      if (e > s) {
        const std::vector<float> v(pos_err.begin() + std::ptrdiff_t(s * nj), pos_err.begin() + std::ptrdiff_t(e * nj));
        cs.max_cm = *std::max_element(v.begin(), v.end());
        cs.p999_cm = percentile(v, 99.9);
      }
      per_clip.push_back(cs);
    }
  }

  if (json) {
    Json j;
    j.begin_object();
    j.value("frames", db.frames).value("joints", nj);
    j.value("mean_joint_error_cm", pos_mean);
    j.value("p95_joint_error_cm", p95).value("p99_joint_error_cm", p99);
    j.value("p999_joint_error_cm", p999);
    j.value("max_joint_error_cm", pos_max);
    j.value("mean_frame_max_error_cm", frame_max_sum / db.frames);
    j.value("mean_rotation_error_deg", rot_mean);
    j.value("p99_rotation_error_deg", rot_p99);
    j.value("raw_bytes", static_cast<unsigned long long>(std::llround(raw_bytes)));
    j.value("compressed_bytes", static_cast<unsigned long long>(std::llround(compressed)));
    j.value("model_bytes", static_cast<unsigned long long>(net->parameter_bytes));
    j.value("database_bytes", static_cast<unsigned long long>(std::llround(database_bytes)));
    j.value("compression_ratio", raw_bytes / compressed);
    j.value("x_dtype", dtype_name(db.x.dtype)).value("z_dtype", dtype_name(db.z.dtype));
    j.value("weights_dtype", weights_dtype(*net));
    j.value("kernel_path", kernel_path_name(model->kernel_path()));
    j.value("decompress_seconds", seconds).value("ns_per_pose_batch256", seconds * 1e9 / db.frames);
    j.begin_array("per_joint");
    for (std::size_t k = 0; k < nj; ++k) {
      const JointStats& s = per_joint[k];
      j.begin_object().value("joint", names[k + 1]).value("mean_cm", s.mean_cm).value("p99_cm", s.p99_cm);
      j.value("max_cm", s.max_cm).value("mean_deg", s.mean_deg).value("p99_deg", s.p99_deg).end_object();
    }
    j.end_array();
    if (worst > 0) {
      j.begin_array("worst_frames");
      for (const WorstFrame& w : worst_frames) {
        j.begin_object().value("clip", w.clip).value("frame", w.frame).value("database_frame", w.database_frame);
        j.value("joint", names[w.joint]).value("error_cm", w.error_cm).end_object();
      }
      j.end_array();
      j.begin_array("per_clip");
      for (const ClipStats& c : per_clip) {
        j.begin_object().value("clip", c.clip).value("frames", c.frames).value("max_cm", c.max_cm);
        j.value("p999_cm", c.p999_cm).end_object();
      }
      j.end_array();
    }
    j.end_object();
    std::printf("%s\n", j.str().c_str());
    return 0;
  }
  std::printf("frames %u, joints %zu, kernel path %s\n", db.frames, nj, kernel_path_name(model->kernel_path()));
  std::printf("joint error (cm): mean %.4f, p95 %.4f, p99 %.4f, p99.9 %.4f, max %.4f\n", pos_mean, p95, p99, p999,
              pos_max);
  std::printf("rotation error (deg): mean %.4f, p99 %.4f\n", rot_mean, rot_p99);
  std::printf("bytes: raw %.0f, compressed %.0f (model %zu + database %.0f), ratio %.3f\n", raw_bytes, compressed,
              net->parameter_bytes, database_bytes, raw_bytes / compressed);
  std::size_t width = 5;
  for (std::size_t k = 1; k < joints; ++k) width = std::max(width, names[k].size());
  const int w = static_cast<int>(width);
  std::printf("\n%-*s %10s %10s %10s %10s %10s\n", w, "joint", "mean cm", "p99 cm", "max cm", "mean deg", "p99 deg");
  for (std::size_t k = 0; k < nj; ++k) {
    const JointStats& s = per_joint[k];
    std::printf("%-*s %10.4f %10.4f %10.4f %10.4f %10.4f\n", w, names[k + 1].c_str(), s.mean_cm, s.p99_cm, s.max_cm,
                s.mean_deg, s.p99_deg);
  }
  if (worst > 0) {
    std::printf("\nworst frames (clip, frame in clip, database frame, joint, error cm):\n");
    for (const WorstFrame& f : worst_frames)
      std::printf("  %s %zu (%zu) %s %.4f\n", f.clip.empty() ? "-" : f.clip.c_str(), f.frame, f.database_frame,
                  names[f.joint].c_str(), f.error_cm);
    std::printf("\nper clip (frames, max cm, p99.9 cm):\n");
    for (const ClipStats& c : per_clip)
      std::printf("  %s: %zu frames, max %.4f, p99.9 %.4f\n", c.clip.c_str(), c.frames, c.max_cm, c.p999_cm);
  }
  return 0;
}

}  // namespace lmm::tools
