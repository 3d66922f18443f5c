// lmm compare MODEL RAW: decompress every frame in C++, decode both poses, and report the same
// figures as the trainer's `evaluate --json` (train/lmm_train/evaluate.py), so the two can be
// checked against each other.
#include <algorithm>
#include <chrono>
#include <cmath>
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

}  // namespace

int command_compare(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf("usage: lmm compare MODEL RAW [--json]\n\n"
                "Decompresses every frame of MODEL's database, decodes it and the raw pose vectors of RAW\n"
                "with forward kinematics, and prints the joint errors (cm), the rotation error (degrees),\n"
                "the bytes and the compression ratio, as 'lmm_train evaluate' does.\n");
    return 0;
  }
  std::vector<std::string> files;
  bool json = false;
  for (const std::string& a : args) {
    if (a == "--json") {
      json = true;
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "lmm compare: unknown option '%s'\n", a.c_str());
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "usage: lmm compare MODEL RAW [--json]\n");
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
    std::fprintf(stderr, "lmm compare: %s and %s have different skeletons or pose layouts\n", files[0].c_str(), files[1].c_str());
    return 1;
  }
  if (db.frames != rdb.frames) {
    std::fprintf(stderr, "lmm compare: %s has %u frames, %s %u\n", files[0].c_str(), db.frames, files[1].c_str(), rdb.frames);
    return 1;
  }
  const NetworkInfo* net = model->network(NetworkRole::Decompressor);
  if (!net) {
    std::fprintf(stderr, "lmm compare: %s has no decompressor\n", files[0].c_str());
    return 1;
  }

  const std::size_t batch = 256, ys = model->pose_size();
  const std::size_t joints = model->skeleton().joint_count();
  Workspace ws(*model, batch);
  std::vector<float> y(batch * ys), y_raw(ys);
  std::vector<std::uint32_t> frames(batch);
  Pose pose(model->skeleton()), truth(raw->skeleton());
  std::vector<float> pos_err, rot_err;
  pos_err.reserve(std::size_t(db.frames) * (joints - 1));
  rot_err.reserve(std::size_t(db.frames) * (joints - 1));
  double frame_max_sum = 0.0;
  double seconds = 0.0;
  for (std::uint32_t start = 0; start < db.frames; start += batch) {
    const std::size_t n = std::min<std::size_t>(batch, db.frames - start);
    for (std::size_t i = 0; i < n; ++i) frames[i] = start + static_cast<std::uint32_t>(i);
    const auto t0 = std::chrono::steady_clock::now();
    Status st = decompress_frames(*model, Span<const std::uint32_t>(frames.data(), n), ws, Span<float>(y.data(), n * ys));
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
      double frame_max = 0.0;
      for (std::size_t j = 1; j < joints; ++j) {
        const Vec3& a = pose.global_positions[j];
        const Vec3& b = truth.global_positions[j];
        const double dx = double(a.x) - b.x, dy = double(a.y) - b.y, dz = double(a.z) - b.z;
        const double e = std::sqrt(dx * dx + dy * dy + dz * dz) * 100.0;
        pos_err.push_back(static_cast<float>(e));
        frame_max = std::max(frame_max, e);
        const Quat& p = pose.global_rotations[j];
        const Quat& q = truth.global_rotations[j];
        const double d = std::fabs(double(p.w) * q.w + double(p.x) * q.x + double(p.y) * q.y + double(p.z) * q.z);
        rot_err.push_back(static_cast<float>(2.0 * std::acos(std::min(1.0, d)) * 57.29577951308232));
      }
      frame_max_sum += frame_max;
    }
  }
  double pos_sum = 0.0, rot_sum = 0.0;
  for (float e : pos_err) pos_sum += e;
  for (float e : rot_err) rot_sum += e;
  const double raw_bytes = rows_bytes(rdb.x) + rows_bytes(rdb.y);
  const double database_bytes = rows_bytes(db.x) + rows_bytes(db.z);
  const double compressed = double(net->parameter_bytes) + database_bytes;

  Json j;
  j.begin_object();
  j.value("frames", db.frames).value("joints", joints - 1);
  j.value("mean_joint_error_cm", pos_sum / double(pos_err.size()));
  j.value("p95_joint_error_cm", percentile(pos_err, 95)).value("p99_joint_error_cm", percentile(pos_err, 99));
  j.value("max_joint_error_cm", double(*std::max_element(pos_err.begin(), pos_err.end())));
  j.value("mean_frame_max_error_cm", frame_max_sum / db.frames);
  j.value("mean_rotation_error_deg", rot_sum / double(rot_err.size()));
  j.value("p99_rotation_error_deg", percentile(rot_err, 99));
  j.value("raw_bytes", static_cast<unsigned long long>(std::llround(raw_bytes)));
  j.value("compressed_bytes", static_cast<unsigned long long>(std::llround(compressed)));
  j.value("model_bytes", static_cast<unsigned long long>(net->parameter_bytes));
  j.value("database_bytes", static_cast<unsigned long long>(std::llround(database_bytes)));
  j.value("compression_ratio", raw_bytes / compressed);
  j.value("x_dtype", dtype_name(db.x.dtype)).value("z_dtype", dtype_name(db.z.dtype));
  j.value("weights_dtype", weights_dtype(*net));
  j.value("kernel_path", kernel_path_name(model->kernel_path()));
  j.value("decompress_seconds", seconds).value("ns_per_pose_batch256", seconds * 1e9 / db.frames);
  j.end_object();
  if (json) {
    std::printf("%s\n", j.str().c_str());
  } else {
    std::printf("frames %u, joints %zu, kernel path %s\n", db.frames, joints - 1, kernel_path_name(model->kernel_path()));
    std::printf("joint error (cm): mean %.4f, p95 %.4f, p99 %.4f, max %.4f\n", pos_sum / double(pos_err.size()),
                percentile(pos_err, 95), percentile(pos_err, 99), double(*std::max_element(pos_err.begin(), pos_err.end())));
    std::printf("rotation error (deg): mean %.4f\n", rot_sum / double(rot_err.size()));
    std::printf("bytes: raw %.0f, compressed %.0f (model %zu + database %.0f), ratio %.3f\n", raw_bytes, compressed,
                net->parameter_bytes, database_bytes, raw_bytes / compressed);
  }
  return 0;
}

}  // namespace lmm::tools
