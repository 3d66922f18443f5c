// lmm_memory: what it costs to hold each database ready to serve. Each case runs in a fresh
// child process (this program re-executed), which loads its file, touches every row once as
// serving would, and reports its peak resident memory; an empty child gives the baseline.
//
//   lmm_memory --model model.lmm --raw raw.lmm [--json]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "child.h"
#include "lmm/lmm.h"
#include "measure.h"

namespace {

int child(const std::string& mode, const std::string& path) {
  double checksum = 0.0;
  if (mode != "empty") {
    auto m = lmm::Model::load_file(path);
    if (!m) {
      std::fprintf(stderr, "lmm_memory: %s\n", m.status().message().c_str());
      return 1;
    }
    std::vector<float> y(m->pose_size());
    if (mode == "raw") {
      for (std::uint32_t f = 0; f < m->database().frames; ++f) {
        if (!lmm::lookup_raw_frame(*m, f, y)) return 1;
        checksum += y[0];
      }
    } else {
      lmm::Workspace ws(*m);
      for (std::uint32_t f = 0; f < m->database().frames; ++f) {
        if (!lmm::decompress_frame(*m, f, ws, y)) return 1;
        checksum += y[0];
      }
    }
  }
  std::printf("%ld %ld %.3f\n", lmm::bench::status_kib("VmHWM:"), lmm::bench::status_kib("VmRSS:"), checksum);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, raw_path;
  bool json = false, bytes_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--child" && i + 2 < argc) return child(argv[i + 1], argv[i + 2]);
    if (a == "--model" && i + 1 < argc) {
      model_path = argv[++i];
    } else if (a == "--raw" && i + 1 < argc) {
      raw_path = argv[++i];
    } else if (a == "--json") {
      json = true;
    } else if (a == "--bytes-only") {
      bytes_only = true;  // no child processes (under qemu-user, which cannot re-execute itself)
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: lmm_memory --model model.lmm --raw raw.lmm [--json] [--bytes-only]\n\n"
          "Bytes of the raw pose database and of the model + compressed database, the compression\n"
          "ratio, and the peak resident memory of a process serving each (minus an empty one's).\n");
      return 0;
    } else {
      std::fprintf(stderr, "lmm_memory: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (model_path.empty() || raw_path.empty()) {
    std::fprintf(stderr, "usage: lmm_memory --model model.lmm --raw raw.lmm [--json]\n");
    return 2;
  }
  auto model = lmm::Model::load_file(model_path);
  auto raw = lmm::Model::load_file(raw_path);
  if (!model || !raw) {
    std::fprintf(stderr, "lmm_memory: %s\n", (!model ? model : raw).status().message().c_str());
    return 1;
  }
  const lmm::DatabaseInfo& md = model->database();
  const lmm::DatabaseInfo& rd = raw->database();
  const lmm::NetworkInfo* net = model->network(lmm::NetworkRole::Decompressor);
  if (!net || !rd.y.present || md.frames != rd.frames) {
    std::fprintf(stderr, "lmm_memory: need a model with a decompressor and a raw file of the same frames\n");
    return 1;
  }
  const double frames = md.frames;
  const lmm::tools::Storage bytes = lmm::tools::storage(*net, md, rd);  // the study's formula, as lmm compare
  const double raw_bytes = bytes.raw_bytes, db_bytes = bytes.database_bytes, model_bytes = bytes.model_bytes;
  long empty = 0, raw_peak = 0, model_peak = 0;
  if (bytes_only) {
    std::printf("frames %.0f: raw %.0f bytes, model %.0f + compressed database %.0f bytes, ratio %.3f\n", frames,
                raw_bytes, model_bytes, db_bytes, bytes.ratio());
    return 0;
  }
  using lmm::bench::run_child;
  if (!run_child(argv[0], {"empty", "-"}, &empty) || !run_child(argv[0], {"raw", raw_path}, &raw_peak) ||
      !run_child(argv[0], {"model", model_path}, &model_peak)) {
    std::fprintf(stderr, "lmm_memory: a measuring child process failed\n");
    return 1;
  }
  const double raw_rss = double(raw_peak - empty) * 1024.0, model_rss = double(model_peak - empty) * 1024.0;
  if (json) {
    std::printf(
        "{\"frames\": %.0f, \"raw_database_bytes\": %.0f, \"model_bytes\": %.0f, \"compressed_database_bytes\": %.0f, "
        "\"raw_bytes_per_frame\": %.3f, \"compressed_bytes_per_frame\": %.3f, \"compression_ratio\": %.4f, "
        "\"raw_peak_rss_bytes\": %.0f, \"model_peak_rss_bytes\": %.0f, \"rss_ratio\": %.4f, "
        "\"empty_process_peak_rss_bytes\": %.0f}\n",
        frames, raw_bytes, model_bytes, db_bytes, raw_bytes / frames, (model_bytes + db_bytes) / frames, bytes.ratio(),
        raw_rss, model_rss, raw_rss / model_rss, double(empty) * 1024.0);
  } else {
    std::printf("frames %.0f\nraw pose database (x + y): %.0f bytes, %.1f per frame\n", frames, raw_bytes,
                raw_bytes / frames);
    std::printf("model %.0f + compressed database (x + z) %.0f bytes, %.1f per frame\n", model_bytes, db_bytes,
                (model_bytes + db_bytes) / frames);
    std::printf("compression ratio (study's formula): %.3f\n", bytes.ratio());
    std::printf("peak resident memory above an empty process: raw %.1f MiB, model %.1f MiB (ratio %.2f)\n",
                raw_rss / 1048576.0, model_rss / 1048576.0, raw_rss / model_rss);
  }
  return 0;
}
