// lmm_characters: what a crowd costs. (1) `count` characters in one process on one core, each on
// its own wandering pad: frames per second of the whole crowd, ticked one by one and (learned)
// with one batched call per network. (2) Peak resident memory of a process that serves one
// character, basic (raw.lmm + its search index) or learned (the networks), measured in fresh
// child processes above an empty one, for any number of databases.
//
//   lmm_characters [--raw raw.lmm] --model model.lmm [--int8 model_int8.lmm] [--count 256]
//                  [--frames 600] [--memory-raw R.lmm]... [--memory-model M.lmm]...
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "child.h"
#include "lmm/lmm.h"
#include "measure.h"

namespace {

using Clock = std::chrono::steady_clock;
constexpr float kDt = 1.0f / 60;

// Character i's pad at frame f: a stick that wanders around the circle at its own pace, running
// for three seconds in every six (offset per character), still for one second in ten.
lmm::PadInput wander(std::size_t i, std::size_t f) {
  lmm::PadInput p;
  const float t = float(f) * kDt + float(i) * 0.37f;
  const float a = 0.6f * t + 2.0f * std::sin(0.23f * t + float(i));
  const bool still = std::fmod(t, 10.0f) > 9.0f;
  p.stick_x = still ? 0.0f : std::sin(a);
  p.stick_y = still ? 0.0f : std::cos(a);
  p.run = std::fmod(t + float(i % 6), 6.0f) < 3.0f;
  return p;
}

struct Crowd {
  std::optional<lmm::SearchIndex> index;
  std::vector<lmm::Character> characters;
  std::vector<lmm::Character*> pointers;
};

bool make_crowd(const lmm::Model& model, lmm::CharacterMode mode, std::size_t count, Crowd* crowd) {
  if (mode == lmm::CharacterMode::Basic) {
    auto index = lmm::SearchIndex::build(model);
    if (!index) {
      std::fprintf(stderr, "lmm_characters: %s\n", index.status().message().c_str());
      return false;
    }
    crowd->index.emplace(std::move(index).value());
  }
  lmm::CharacterSettings s;
  s.mode = mode;
  crowd->characters.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    s.search_phase = std::uint32_t(i % s.search_interval);  // the crowd's searches spread over the frames
    auto c = lmm::Character::create(model, crowd->index ? &*crowd->index : nullptr, s,
                                    lmm::Vec3{float(i % 16) * 2.0f, 0.0f, float(i >> 4) * 2.0f}, 0.1f * float(i));
    if (!c) {
      std::fprintf(stderr, "lmm_characters: %s\n", c.status().message().c_str());
      return false;
    }
    crowd->characters.push_back(std::move(c).value());
  }
  for (lmm::Character& c : crowd->characters) crowd->pointers.push_back(&c);
  return true;
}

// Seconds of each of `frames` frames of the crowd (after a second of warm-up), ticked together or
// one by one; empty on failure.
std::vector<double> time_crowd(const lmm::Model& model, lmm::CharacterMode mode, std::size_t count, std::size_t frames,
                               bool batched) {
  Crowd crowd;
  std::vector<double> seconds;
  if (!make_crowd(model, mode, count, &crowd)) return seconds;
  lmm::TickScratch many(model, count), one(model, 1);
  std::vector<lmm::PadInput> pads(count);
  seconds.reserve(frames);
  for (std::size_t f = 0; f < frames + 60; ++f) {
    for (std::size_t i = 0; i < count; ++i) pads[i] = wander(i, f);
    const Clock::time_point start = Clock::now();
    bool ok = true;
    if (batched) {
      ok = bool(lmm::tick_characters(crowd.pointers, pads, kDt, many));
    } else {
      for (std::size_t i = 0; i < count && ok; ++i) ok = bool(crowd.characters[i].tick(pads[i], kDt, one));
    }
    if (!ok) return {};
    if (f >= 60) seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  return seconds;
}

// The child: load, (index,) one character, two seconds of ticks; print the peak resident KiB.
int child(const std::string& mode, const std::string& path) {
  if (mode != "empty") {
    auto m = lmm::Model::load_file(path);
    if (!m) {
      std::fprintf(stderr, "lmm_characters: %s\n", m.status().message().c_str());
      return 1;
    }
    Crowd crowd;
    const lmm::CharacterMode cm = mode == "basic" ? lmm::CharacterMode::Basic : lmm::CharacterMode::Learned;
    if (!make_crowd(*m, cm, 1, &crowd)) return 1;
    lmm::TickScratch scratch(*m, 1);
    for (std::size_t f = 0; f < 120; ++f)
      if (!crowd.characters[0].tick(wander(0, f), kDt, scratch)) return 1;
  }
  std::printf("%ld\n", lmm::bench::status_kib("VmHWM:"));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string raw_path, model_path, int8_path;
  std::vector<std::string> memory_raw, memory_model;
  std::size_t count = 256, frames = 600;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--child" && i + 2 < argc) return child(argv[i + 1], argv[i + 2]);
    const bool has = i + 1 < argc;
    if (a == "--raw" && has) {
      raw_path = argv[++i];
    } else if (a == "--model" && has) {
      model_path = argv[++i];
    } else if (a == "--int8" && has) {
      int8_path = argv[++i];
    } else if (a == "--memory-raw" && has) {
      memory_raw.push_back(argv[++i]);
    } else if (a == "--memory-model" && has) {
      memory_model.push_back(argv[++i]);
    } else if ((a == "--count" || a == "--frames") && has) {
      const long v = std::strtol(argv[++i], nullptr, 10);
      if (v < 1 || v > 100000) {
        std::fprintf(stderr, "lmm_characters: %s must be in [1, 100000]\n", a.c_str());
        return 2;
      }
      (a == "--count" ? count : frames) = std::size_t(v);
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: lmm_characters [--raw raw.lmm] --model model.lmm [--int8 model_int8.lmm] [--count 256]\n"
          "                      [--frames 600] [--memory-raw R.lmm]... [--memory-model M.lmm]...\n\n"
          "Frames per second of --count characters on one core (basic on RAW if given; learned on MODEL and\n"
          "INT8, one by one and batched), and the peak resident memory of a process serving one\n"
          "character (basic on each --memory-raw, learned on each --memory-model), as JSON.\n");
      return 0;
    } else {
      std::fprintf(stderr, "lmm_characters: unexpected argument '%s' (--help)\n", a.c_str());
      return 2;
    }
  }
  if (model_path.empty()) {
    std::fprintf(stderr, "usage: lmm_characters [--raw raw.lmm] --model model.lmm [--int8 model_int8.lmm] (--help)\n");
    return 2;
  }
  std::printf("{\"count\": %zu, \"frames\": %zu, \"crowd\": [", count, frames);
  struct Case {
    const char* name;
    std::string path;
    lmm::CharacterMode mode;
  };
  std::vector<Case> cases;
  if (!raw_path.empty()) cases.push_back({"basic", raw_path, lmm::CharacterMode::Basic});
  cases.push_back({"learned float32", model_path, lmm::CharacterMode::Learned});
  if (!int8_path.empty()) cases.push_back({"learned int8", int8_path, lmm::CharacterMode::Learned});
  bool first = true;
  for (const Case& c : cases) {
    auto m = lmm::Model::load_file(c.path);
    if (!m) {
      std::fprintf(stderr, "lmm_characters: %s\n", m.status().message().c_str());
      return 1;
    }
    for (bool batched : {false, true}) {
      if (batched && c.mode == lmm::CharacterMode::Basic) continue;  // basic has no networks to batch
      const std::vector<double> t = time_crowd(*m, c.mode, count, frames, batched);
      if (t.empty()) return 1;
      double s = 0.0;
      std::vector<float> per_character;  // us per character in each crowd frame
      per_character.reserve(t.size());
      for (double x : t) {
        s += x;
        per_character.push_back(float(x * 1e6 / double(count)));
      }
      std::printf(
          "%s{\"case\": \"%s\", \"batched\": %s, \"kernel_path\": \"%s\", \"seconds\": %.6f, "
          "\"crowd_fps\": %.3f, \"us_per_character_frame\": %.4f, \"p50_us_per_character_frame\": %.4f, "
          "\"p99_us_per_character_frame\": %.4f}",
          first ? "" : ", ", c.name, batched ? "true" : "false", lmm::kernel_path_name(m->kernel_path()), s,
          double(frames) / s, s * 1e6 / double(frames * count), lmm::tools::percentile(per_character, 50),
          lmm::tools::percentile(per_character, 99));
      first = false;
      std::fflush(stdout);
    }
  }
  std::printf("], \"memory\": [");
  long empty = 0;
  if (!lmm::bench::run_child(argv[0], {"empty", "-"}, &empty)) return 1;
  first = true;
  for (const auto& [mode, paths] : {std::make_pair("basic", memory_raw), std::make_pair("learned", memory_model)}) {
    for (const std::string& p : paths) {
      long peak = 0;
      if (!lmm::bench::run_child(argv[0], {mode, p}, &peak)) {
        std::fprintf(stderr, "lmm_characters: the %s child on %s failed\n", mode, p.c_str());
        return 1;
      }
      auto m = lmm::Model::load_file(p);
      std::printf(
          "%s{\"mode\": \"%s\", \"file\": \"%s\", \"frames\": %u, \"file_bytes\": %zu, "
          "\"peak_rss_bytes\": %.0f}",
          first ? "" : ", ", mode, p.c_str(), m ? m->database().frames : 0u, m ? m->file_bytes() : 0,
          double(peak - empty) * 1024.0);
      first = false;
    }
  }
  std::printf("], \"empty_process_peak_rss_bytes\": %.0f}\n", double(empty) * 1024.0);
  return 0;
}
