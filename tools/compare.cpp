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
#include <utility>
#include <vector>

#include "commands.h"
#include "json.h"
#include "lmm/lmm.h"
#include "measure.h"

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
constexpr std::size_t kBatch = 256;  // frames decompressed per call (the benchmark's batch)

struct Options {
  std::string model, raw;
  bool json = false;
  std::size_t worst = 0;
};

// 0 when the arguments make Options, else the exit code (2: bad usage).
int parse(const std::vector<std::string>& args, Options* o) {
  std::vector<std::string> files;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--json") {
      o->json = true;
    } else if (a == "--worst") {
      if (i + 1 >= args.size() || !parse_count(args[i + 1], &o->worst)) {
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
  o->model = files[0];
  o->raw = files[1];
  return 0;
}

// Why MODEL cannot be measured against RAW; empty when it can.
std::string check(const Model& model, const Model& raw, const Options& o) {
  const DatabaseInfo& db = model.database();
  const DatabaseInfo& rdb = raw.database();
  if (!rdb.y.present) return o.raw + " has no pose vectors y (is it a raw.lmm?)";
  if (model.skeleton().names != raw.skeleton().names || model.pose_size() != raw.pose_size())
    return o.model + " and " + o.raw + " have different skeletons or pose layouts";
  if (db.frames != rdb.frames)
    return o.model + " has " + std::to_string(db.frames) + " frames, " + o.raw + " " + std::to_string(rdb.frames);
  // Every figure is a mean or a percentile over (frame, joint): with no frames or no joint but
  // the simulation bone there is nothing to measure.
  if (db.frames == 0) return o.model + " has no database frames: nothing to compare";
  if (model.skeleton().joint_count() < 2)
    return o.model + " has no joints besides the simulation bone: nothing to compare";
  if (!model.network(NetworkRole::Decompressor)) return o.model + " has no decompressor";
  return {};
}

// Frame-major [frame][joint 1..J-1] errors, as the trainer's [frames, J-1] arrays.
struct Errors {
  std::size_t frames = 0, joints = 0;  // joints: J-1
  std::vector<float> position_cm, rotation_deg;
  std::vector<float> frame_max;          // each frame's largest position error
  std::vector<std::size_t> frame_joint;  // 1..J-1: the joint of that error
  double seconds = 0.0;                  // in decompress_frames
};

void add_frame(const Pose& pose, const Pose& truth, Errors* e) {
  float fmax = 0.0f;
  std::size_t fjoint = 1;
  for (std::size_t j = 1; j < pose.joint_count(); ++j) {
    const Vec3& a = pose.global_positions[j];
    const Vec3& b = truth.global_positions[j];
    const double dx = double(a.x) - b.x, dy = double(a.y) - b.y, dz = double(a.z) - b.z;
    const float err = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz) * 100.0);
    e->position_cm.push_back(err);
    // Strictly greater: the first joint wins a tie, as numpy's argmax.
    if (j == 1 || err > fmax) {
      fmax = err;
      fjoint = j;
    }
    const Quat& p = pose.global_rotations[j];
    const Quat& q = truth.global_rotations[j];
    const double d = std::fabs(double(p.w) * q.w + double(p.x) * q.x + double(p.y) * q.y + double(p.z) * q.z);
    e->rotation_deg.push_back(static_cast<float>(2.0 * std::acos(std::min(1.0, d)) * kDegreesPerRadian));
  }
  e->frame_max.push_back(fmax);
  e->frame_joint.push_back(fjoint);
}

// Decompresses every frame of MODEL in C++, decodes it and RAW's pose and measures the joints.
Status measure(const Model& model, const Model& raw, Errors* e) {
  const std::uint32_t frames = model.database().frames;
  const std::size_t ys = model.pose_size();
  e->frames = frames;
  e->joints = model.skeleton().joint_count() - 1;
  e->position_cm.reserve(std::size_t(frames) * e->joints);
  e->rotation_deg.reserve(std::size_t(frames) * e->joints);
  Workspace ws(model, kBatch);
  std::vector<float> y(kBatch * ys), y_raw(ys);
  std::vector<std::uint32_t> batch(kBatch);
  Pose pose(model.skeleton()), truth(raw.skeleton());
  for (std::uint32_t start = 0; start < frames; start += kBatch) {
    const std::size_t n = std::min<std::size_t>(kBatch, frames - start);
    for (std::size_t i = 0; i < n; ++i) batch[i] = start + static_cast<std::uint32_t>(i);
    const auto t0 = std::chrono::steady_clock::now();
    Status st = decompress_frames(model, Span<const std::uint32_t>(batch.data(), n), ws, Span<float>(y.data(), n * ys));
    e->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!st) return st;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(st = lookup_raw_frame(raw, batch[i], y_raw)) || !(st = decode_pose(raw, y_raw, truth)) ||
          !(st = decode_pose(model, Span<const float>(y.data() + i * ys, ys), pose)))
        return st;
      add_frame(pose, truth, e);
    }
  }
  return Status::success();
}

struct JointStats {
  double mean_cm, p99_cm, max_cm, mean_deg, p99_deg;
};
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

double mean(const std::vector<float>& v) {
  double sum = 0.0;
  for (float x : v) sum += x;
  return sum / double(v.size());
}

std::vector<JointStats> per_joint(const Errors& e) {
  std::vector<JointStats> out(e.joints);
  std::vector<float> pc(e.frames), rc(e.frames);
  for (std::size_t j = 0; j < e.joints; ++j) {
    for (std::size_t f = 0; f < e.frames; ++f) {
      pc[f] = e.position_cm[f * e.joints + j];
      rc[f] = e.rotation_deg[f * e.joints + j];
    }
    out[j] = {mean(pc), percentile(pc, 99), *std::max_element(pc.begin(), pc.end()), mean(rc), percentile(rc, 99)};
  }
  return out;
}

// The `count` frames of largest error, largest first. Where clips overlap (the validator does not
// forbid it) the later one wins, as the trainer's evaluate assigns them.
std::vector<WorstFrame> worst_frames(const Errors& e, const std::vector<Clip>& clips, std::size_t count) {
  std::vector<long> clip_of(e.frames, -1);
  for (std::size_t c = 0; c < clips.size(); ++c)
    for (std::uint32_t f = clips[c].start; f < clips[c].end && f < e.frames; ++f) clip_of[f] = long(c);
  std::vector<std::size_t> order(e.frames);
  for (std::size_t f = 0; f < order.size(); ++f) order[f] = f;
  // Stable: equal errors keep frame order, as numpy's argsort(kind="stable") of -max.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return e.frame_max[a] > e.frame_max[b]; });
  std::vector<WorstFrame> out;
  for (std::size_t k = 0; k < std::min(count, order.size()); ++k) {
    const std::size_t f = order[k];
    const Clip* clip = clip_of[f] >= 0 ? &clips[std::size_t(clip_of[f])] : nullptr;
    out.push_back(
        {clip ? clip->name : std::string(), clip ? f - clip->start : f, f, e.frame_joint[f], double(e.frame_max[f])});
  }
  return out;
}

std::vector<ClipStats> per_clip(const Errors& e, const std::vector<Clip>& clips) {
  std::vector<ClipStats> out;
  for (const Clip& c : clips) {
    const std::size_t s = std::min<std::size_t>(c.start, e.frames), end = std::min<std::size_t>(c.end, e.frames);
    ClipStats cs{c.name, end > s ? end - s : 0, 0.0, 0.0};
    if (end > s) {
      const std::vector<float> v(e.position_cm.begin() + std::ptrdiff_t(s * e.joints),
                                 e.position_cm.begin() + std::ptrdiff_t(end * e.joints));
      cs.max_cm = *std::max_element(v.begin(), v.end());
      cs.p999_cm = percentile(v, 99.9);
    }
    out.push_back(cs);
  }
  return out;
}

// Joints of the skeleton's 1..J-1 with their mean / p99 / max position error over every frame:
// the end effectors (the leaves, which no joint has as its parent: hands, toes, head) and the
// rest, as the trainer's evaluate groups them.
struct JointGroup {
  std::vector<std::size_t> joints;
  double mean_cm = 0, p99_cm = 0, max_cm = 0;
};

JointGroup joint_group(const Errors& e, std::vector<std::size_t> joints) {
  JointGroup g;
  g.joints = std::move(joints);
  std::vector<float> v;
  v.reserve(e.frames * g.joints.size());
  for (std::size_t f = 0; f < e.frames; ++f)
    for (std::size_t j : g.joints) v.push_back(e.position_cm[f * e.joints + j - 1]);
  if (!v.empty()) {
    g.mean_cm = mean(v);
    g.p99_cm = percentile(v, 99);
    g.max_cm = *std::max_element(v.begin(), v.end());
  }
  return g;
}

// (end effectors, the other joints) of a skeleton's parents.
std::pair<std::vector<std::size_t>, std::vector<std::size_t>> leaves_and_rest(const std::vector<int>& parents) {
  std::vector<bool> has_child(parents.size(), false);
  for (int p : parents)
    if (p >= 0) has_child[std::size_t(p)] = true;
  std::pair<std::vector<std::size_t>, std::vector<std::size_t>> out;
  for (std::size_t j = 1; j < parents.size(); ++j) (has_child[j] ? out.second : out.first).push_back(j);
  return out;
}

// Everything `compare` prints, keyed as the trainer's `evaluate --json`.
struct Report {
  std::size_t frames = 0, joints = 0;
  double mean_cm = 0, p95_cm = 0, p99_cm = 0, p999_cm = 0, max_cm = 0, mean_frame_max_cm = 0;
  double mean_deg = 0, p99_deg = 0, seconds = 0;
  Storage bytes;
  std::string x_dtype, z_dtype, weights_dtype, kernel_path;
  std::uint32_t corrected_frames = 0;
  std::vector<std::string> names;  // joints 0..J-1
  std::vector<JointStats> joints_stats;
  JointGroup end_effectors, other_joints;
  bool tail = false;
  std::vector<WorstFrame> worst;
  std::vector<ClipStats> clips;
};

Report summarise(const Model& model, const Model& raw, const Errors& e, std::size_t worst) {
  const DatabaseInfo& db = model.database();
  const NetworkInfo& net = *model.network(NetworkRole::Decompressor);
  Report r;
  r.frames = e.frames;
  r.joints = e.joints;
  r.mean_cm = mean(e.position_cm);
  r.p95_cm = percentile(e.position_cm, 95);
  r.p99_cm = percentile(e.position_cm, 99);
  r.p999_cm = percentile(e.position_cm, 99.9);
  r.max_cm = *std::max_element(e.frame_max.begin(), e.frame_max.end());
  r.mean_frame_max_cm = mean(e.frame_max);
  r.mean_deg = mean(e.rotation_deg);
  r.p99_deg = percentile(e.rotation_deg, 99);
  r.seconds = e.seconds;
  r.bytes = storage(net, db, raw.database());
  r.x_dtype = dtype_name(db.x.dtype);
  r.z_dtype = db.z_keys.present ? "keys" : dtype_name(db.z.dtype);
  r.corrected_frames = db.y_corrections.frames;
  r.weights_dtype = weights_dtype(net);
  r.kernel_path = kernel_path_name(model.kernel_path());
  r.names = model.skeleton().names;
  r.joints_stats = per_joint(e);
  const auto [ends, rest] = leaves_and_rest(model.skeleton().parents);
  r.end_effectors = joint_group(e, ends);
  r.other_joints = joint_group(e, rest);
  r.tail = worst > 0;
  if (r.tail) {
    r.worst = worst_frames(e, db.clips, worst);
    r.clips = per_clip(e, db.clips);
  }
  return r;
}

unsigned long long whole(double bytes) { return static_cast<unsigned long long>(std::llround(bytes)); }

void print_json(const Report& r) {
  Json j;
  j.begin_object();
  j.value("frames", r.frames).value("joints", r.joints);
  j.value("mean_joint_error_cm", r.mean_cm);
  j.value("p95_joint_error_cm", r.p95_cm).value("p99_joint_error_cm", r.p99_cm);
  j.value("p999_joint_error_cm", r.p999_cm);
  j.value("max_joint_error_cm", r.max_cm);
  j.value("mean_frame_max_error_cm", r.mean_frame_max_cm);
  j.value("mean_rotation_error_deg", r.mean_deg);
  j.value("p99_rotation_error_deg", r.p99_deg);
  j.value("raw_bytes", whole(r.bytes.raw_bytes));
  j.value("compressed_bytes", whole(r.bytes.compressed_bytes()));
  j.value("model_bytes", whole(r.bytes.model_bytes));
  j.value("database_bytes", whole(r.bytes.database_bytes));
  j.value("latent_bytes", whole(r.bytes.latent_bytes));
  j.value("correction_bytes", whole(r.bytes.correction_bytes));
  j.value("corrected_frames", r.corrected_frames);
  j.value("compression_ratio", r.bytes.ratio());
  j.value("x_dtype", r.x_dtype).value("z_dtype", r.z_dtype);
  j.value("weights_dtype", r.weights_dtype);
  j.value("kernel_path", r.kernel_path);
  j.value("decompress_seconds", r.seconds).value("ns_per_pose_batch256", r.seconds * 1e9 / double(r.frames));
  j.begin_array("per_joint");
  for (std::size_t k = 0; k < r.joints; ++k) {
    const JointStats& s = r.joints_stats[k];
    j.begin_object().value("joint", r.names[k + 1]).value("mean_cm", s.mean_cm).value("p99_cm", s.p99_cm);
    j.value("max_cm", s.max_cm).value("mean_deg", s.mean_deg).value("p99_deg", s.p99_deg).end_object();
  }
  j.end_array();
  for (const auto& [key, g] : {std::pair<const char*, const JointGroup*>{"end_effectors", &r.end_effectors},
                               std::pair<const char*, const JointGroup*>{"other_joints", &r.other_joints}}) {
    j.begin_object(key).begin_array("joints");
    for (std::size_t joint : g->joints) j.value(nullptr, r.names[joint]);
    j.end_array().value("mean_cm", g->mean_cm).value("p99_cm", g->p99_cm).value("max_cm", g->max_cm).end_object();
  }
  if (r.tail) {
    j.begin_array("worst_frames");
    for (const WorstFrame& w : r.worst) {
      j.begin_object().value("clip", w.clip).value("frame", w.frame).value("database_frame", w.database_frame);
      j.value("joint", r.names[w.joint]).value("error_cm", w.error_cm).end_object();
    }
    j.end_array();
    j.begin_array("per_clip");
    for (const ClipStats& c : r.clips) {
      j.begin_object().value("clip", c.clip).value("frames", c.frames).value("max_cm", c.max_cm);
      j.value("p999_cm", c.p999_cm).end_object();
    }
    j.end_array();
  }
  j.end_object();
  std::printf("%s\n", j.str().c_str());
}

void print_text(const Report& r) {
  std::printf("frames %zu, joints %zu, kernel path %s\n", r.frames, r.joints, r.kernel_path.c_str());
  std::printf("joint error (cm): mean %.4f, p95 %.4f, p99 %.4f, p99.9 %.4f, max %.4f\n", r.mean_cm, r.p95_cm, r.p99_cm,
              r.p999_cm, r.max_cm);
  std::printf("rotation error (deg): mean %.4f, p99 %.4f\n", r.mean_deg, r.p99_deg);
  std::printf(
      "end effectors (the skeleton's leaves) (cm): mean %.4f, p99 %.4f, max %.4f; other joints: mean %.4f, "
      "p99 %.4f, max %.4f\n",
      r.end_effectors.mean_cm, r.end_effectors.p99_cm, r.end_effectors.max_cm, r.other_joints.mean_cm,
      r.other_joints.p99_cm, r.other_joints.max_cm);
  std::printf("bytes: raw %.0f, compressed %.0f (model %.0f + database %.0f), ratio %.3f\n", r.bytes.raw_bytes,
              r.bytes.compressed_bytes(), r.bytes.model_bytes, r.bytes.database_bytes, r.bytes.ratio());
  std::size_t width = 5;
  for (std::size_t k = 1; k < r.names.size(); ++k) width = std::max(width, r.names[k].size());
  const int w = static_cast<int>(width);
  std::printf("\n%-*s %10s %10s %10s %10s %10s\n", w, "joint", "mean cm", "p99 cm", "max cm", "mean deg", "p99 deg");
  for (std::size_t k = 0; k < r.joints; ++k) {
    const JointStats& s = r.joints_stats[k];
    std::printf("%-*s %10.4f %10.4f %10.4f %10.4f %10.4f\n", w, r.names[k + 1].c_str(), s.mean_cm, s.p99_cm, s.max_cm,
                s.mean_deg, s.p99_deg);
  }
  if (!r.tail) return;
  std::printf("\nworst frames (clip, frame in clip, database frame, joint, error cm):\n");
  for (const WorstFrame& f : r.worst)
    std::printf("  %s %zu (%zu) %s %.4f\n", f.clip.empty() ? "-" : f.clip.c_str(), f.frame, f.database_frame,
                r.names[f.joint].c_str(), f.error_cm);
  std::printf("\nper clip (frames, max cm, p99.9 cm):\n");
  for (const ClipStats& c : r.clips)
    std::printf("  %s: %zu frames, max %.4f, p99.9 %.4f\n", c.clip.c_str(), c.frames, c.max_cm, c.p999_cm);
}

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
  Options o;
  if (const int code = parse(args, &o)) return code;
  std::optional<Model> model = load_model("compare", o.model);
  if (!model) return 1;
  std::optional<Model> raw = load_model("compare", o.raw);
  if (!raw) return 1;
  if (const std::string problem = check(*model, *raw, o); !problem.empty()) {
    std::fprintf(stderr, "lmm compare: %s\n", problem.c_str());
    return 1;
  }
  Errors e;
  if (const Status st = measure(*model, *raw, &e); !st) {
    std::fprintf(stderr, "lmm compare: %s\n", st.message().c_str());
    return 1;
  }
  const Report r = summarise(*model, *raw, e, o.worst);
  if (o.json)
    print_json(r);
  else
    print_text(r);
  return 0;
}

}  // namespace lmm::tools
