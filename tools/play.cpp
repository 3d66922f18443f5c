// lmm play MODEL --input SCRIPT.json --mode basic|learned --out OUT.bvh --stats OUT.json: a
// scripted pad drives one character headless at the model's rate; the motion goes to BVH and
// per-frame figures (stage times, transitions, desired against actual root velocity and facing,
// foot sliding) to JSON. With --beside RAW a basic character runs on the same pad in the same
// process, and the stats say how far this character's pose is from it.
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
#include "json.h"
#include "json_read.h"
#include "lmm/lmm.h"
#include "measure.h"

namespace lmm::tools {
namespace {

constexpr const char* kUsage =
    "usage: lmm play MODEL --input SCRIPT.json --mode basic|learned [--out OUT.bvh] [--stats OUT.json]\n"
    "                [--beside RAW] [--interval N] [--halflife S] [--search boxes|brute] [--storage f32|f16|i8]\n";

constexpr double kMaxScriptSeconds = 3600.0;
constexpr double kCentimetres = 100.0;

// One key of a script: the stick is interpolated linearly to the next key; the buttons and the
// facing are held until the next key.
struct Key {
  double t = 0.0;
  PadInput pad;
};

struct Script {
  std::string name;
  double duration = 0.0;
  std::vector<Key> keys;
};

struct Options {
  std::string model, input, out, stats, beside;
  CharacterMode mode = CharacterMode::Basic;
  bool have_mode = false;
  long interval = 10;
  double halflife = CharacterSettings{}.inertialization_halflife;
  SearchMethod method = SearchMethod::BoundingBoxes;
  DType storage = DType::F32;
};

bool number_in(const JsonValue& v, double lo, double hi, double* out) {
  if (v.kind != JsonValue::Kind::Number || !std::isfinite(v.number) || v.number < lo || v.number > hi) return false;
  *out = v.number;
  return true;
}

bool pair_in(const JsonValue& v, double lo, double hi, float* a, float* b) {
  double x, y;
  if (v.kind != JsonValue::Kind::Array || v.array.size() != 2 || !number_in(v.array[0], lo, hi, &x) ||
      !number_in(v.array[1], lo, hi, &y))
    return false;
  *a = float(x);
  *b = float(y);
  return true;
}

// The script at `path`, or false with `error` naming what is wrong and where.
bool load_script(const std::string& path, Script* script, std::string* error) {
  std::vector<std::uint8_t> bytes;
  if (!read_file(path, &bytes)) {
    *error = path + ": cannot be read";
    return false;
  }
  JsonValue root;
  std::string why;
  if (!parse_json(std::string(bytes.begin(), bytes.end()), &root, &why)) {
    *error = path + ": not JSON (" + why + ")";
    return false;
  }
  auto fail = [&](const std::string& what) {
    *error = path + ": " + what;
    return false;
  };
  if (root.kind != JsonValue::Kind::Object) return fail("expected an object with \"duration\" and \"keys\"");
  for (const auto& [k, v] : root.object)
    if (k != "name" && k != "about" && k != "duration" && k != "keys")
      return fail("unknown member \"" + k + "\" (expected name, about, duration, keys)");
  if (const JsonValue* n = root.find("name"); n && n->kind == JsonValue::Kind::String) script->name = n->string;
  const JsonValue* duration = root.find("duration");
  if (!duration || !number_in(*duration, 1e-3, kMaxScriptSeconds, &script->duration))
    return fail("\"duration\" must be a number of seconds in (0, 3600]");
  const JsonValue* keys = root.find("keys");
  if (!keys || keys->kind != JsonValue::Kind::Array || keys->array.empty())
    return fail("\"keys\" must be a non-empty array of {\"t\", \"stick\", ...}");
  for (std::size_t i = 0; i < keys->array.size(); ++i) {
    const JsonValue& k = keys->array[i];
    const std::string where = "key " + std::to_string(i) + ": ";
    if (k.kind != JsonValue::Kind::Object) return fail(where + "expected an object");
    Key key;
    bool have_t = false, have_stick = false;
    for (const auto& [name, v] : k.object) {
      if (name == "t") {
        if (!number_in(v, 0.0, kMaxScriptSeconds, &key.t)) return fail(where + "\"t\" must be seconds in [0, 3600]");
        have_t = true;
      } else if (name == "stick") {
        if (!pair_in(v, -1.0, 1.0, &key.pad.stick_x, &key.pad.stick_y))
          return fail(where + "\"stick\" must be [x, y], each in [-1, 1]");
        have_stick = true;
      } else if (name == "face") {
        if (!pair_in(v, -1.0, 1.0, &key.pad.face_x, &key.pad.face_y) ||
            key.pad.face_x * key.pad.face_x + key.pad.face_y * key.pad.face_y < 1e-6f)
          return fail(where + "\"face\" must be a direction [x, y], each in [-1, 1], not [0, 0]");
        key.pad.strafe = true;
      } else if (name == "run") {
        if (v.kind != JsonValue::Kind::Bool) return fail(where + "\"run\" must be true or false");
        key.pad.run = v.boolean;
      } else {
        std::string what = where;
        what += "unknown member \"" + name + "\" (expected t, stick, run, face)";
        return fail(what);
      }
    }
    if (!have_t || !have_stick) return fail(where + "needs \"t\" and \"stick\"");
    if (!script->keys.empty() && key.t <= script->keys.back().t)
      return fail(where + "\"t\" must be later than the key before");
    script->keys.push_back(key);
  }
  return true;
}

// The pad at time t: the stick interpolated between the keys around t, the rest held.
PadInput pad_at(const Script& s, double t) {
  std::size_t k = 0;
  while (k + 1 < s.keys.size() && s.keys[k + 1].t <= t) ++k;
  PadInput pad = s.keys[k].pad;
  if (t < s.keys[k].t) {
    pad.stick_x = pad.stick_y = 0.0f;  // before the first key the pad is still
  } else if (k + 1 < s.keys.size()) {
    const Key& a = s.keys[k];
    const Key& b = s.keys[k + 1];
    const float u = float((t - a.t) / (b.t - a.t));
    pad.stick_x = a.pad.stick_x + (b.pad.stick_x - a.pad.stick_x) * u;
    pad.stick_y = a.pad.stick_y + (b.pad.stick_y - a.pad.stick_y) * u;
  }
  return pad;
}

int parse(const std::vector<std::string>& args, Options* o) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--input" && has_value) {
      o->input = args[++i];
    } else if (a == "--out" && has_value) {
      o->out = args[++i];
    } else if (a == "--stats" && has_value) {
      o->stats = args[++i];
    } else if (a == "--beside" && has_value) {
      o->beside = args[++i];
    } else if (a == "--mode" && has_value) {
      const std::string& m = args[++i];
      if (m != "basic" && m != "learned") {
        std::fprintf(stderr, "lmm play: --mode must be basic or learned, got '%s'\n", m.c_str());
        return 2;
      }
      o->mode = m == "basic" ? CharacterMode::Basic : CharacterMode::Learned;
      o->have_mode = true;
    } else if (a == "--interval" && has_value) {
      char* end = nullptr;
      o->interval = std::strtol(args[++i].c_str(), &end, 10);
      if (*end || o->interval < 1 || o->interval > 600) {
        std::fprintf(stderr, "lmm play: --interval must be frames in [1, 600], got '%s'\n", args[i].c_str());
        return 2;
      }
    } else if (a == "--halflife" && has_value) {
      char* end = nullptr;
      o->halflife = std::strtod(args[++i].c_str(), &end);
      if (*end || !(o->halflife > 0.0) || o->halflife > 10.0) {
        std::fprintf(stderr, "lmm play: --halflife must be seconds in (0, 10], got '%s'\n", args[i].c_str());
        return 2;
      }
    } else if (a == "--search" && has_value) {
      const std::string& m = args[++i];
      if (m != "boxes" && m != "brute") {
        std::fprintf(stderr, "lmm play: --search must be boxes or brute, got '%s'\n", m.c_str());
        return 2;
      }
      o->method = m == "boxes" ? SearchMethod::BoundingBoxes : SearchMethod::BruteForce;
    } else if (a == "--storage" && has_value) {
      const std::string& m = args[++i];
      if (m == "f32") {
        o->storage = DType::F32;
      } else if (m == "f16") {
        o->storage = DType::F16;
      } else if (m == "i8") {
        o->storage = DType::I8;
      } else {
        std::fprintf(stderr, "lmm play: --storage must be f32, f16 or i8, got '%s'\n", m.c_str());
        return 2;
      }
    } else if (o->model.empty() && a.rfind("--", 0) != 0) {
      o->model = a;
    } else {
      std::fprintf(stderr, "lmm play: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (o->model.empty() || o->input.empty() || !o->have_mode) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  // Never write over an input (by path or through a link).
  for (const std::string* out : {&o->out, &o->stats}) {
    if (out->empty()) continue;
    for (const std::string* in : {&o->model, &o->input, &o->beside}) {
      if (!in->empty() && same_file(*out, *in)) {
        std::fprintf(stderr, "lmm play: %s is an input; write the output elsewhere\n", out->c_str());
        return 2;
      }
    }
  }
  if (!o->out.empty() && o->out == o->stats) {
    std::fprintf(stderr, "lmm play: --out and --stats name the same file\n");
    return 2;
  }
  return 0;
}

// A character with what it needs (the index of a basic one).
struct Player {
  const Model* model = nullptr;
  std::optional<SearchIndex> index;
  std::optional<Character> character;
  std::optional<TickScratch> scratch;
};

Status make_player(const Model& model, const Options& o, CharacterMode mode, Player* p) {
  p->model = &model;
  if (mode == CharacterMode::Basic) {
    SearchIndexOptions io;
    io.storage = o.storage;
    auto index = SearchIndex::build(model, io);
    if (!index) return index.status();
    p->index.emplace(std::move(index).value());
  }
  CharacterSettings settings;
  settings.mode = mode;
  settings.search_interval = std::uint32_t(o.interval);
  settings.inertialization_halflife = float(o.halflife);
  settings.search_method = o.method;
  settings.measure_time = true;
  auto c = Character::create(model, p->index ? &*p->index : nullptr, settings);
  if (!c) return c.status();
  p->character.emplace(std::move(c).value());
  p->scratch.emplace(model, 1);
  return Status::success();
}

// The bytes a mode needs besides the characters: basic the database x and y and the index,
// learned its three networks (as stored, and as repacked for the kernels).
double shared_bytes(const Player& p, CharacterMode mode) {
  if (mode == CharacterMode::Basic) {
    const DatabaseInfo& db = p.model->database();
    return double(db.x.bytes + db.y.bytes + (p.index ? p.index->bytes() : 0));
  }
  double bytes = double(p.model->packed_bytes());
  for (NetworkRole r : {NetworkRole::Decompressor, NetworkRole::Stepper, NetworkRole::Projector})
    if (const NetworkInfo* n = p.model->network(r)) bytes += double(n->parameter_bytes);
  return bytes;
}

struct Frame {
  TickStats tick;
  Vec3 desired_velocity, velocity, simulation, root;
  float desired_heading = 0, heading = 0, trajectory_error = 0, facing_error = 0;
  float slide[2] = {0, 0};
  bool contact[2] = {false, false};
  float pose_distance = -1.0f, pose_distance_max = -1.0f;  // cm, with --beside
};

// Not M_PI: POSIX's, which strict C++17 on MinGW (and MSVC without _USE_MATH_DEFINES) lacks.
constexpr double kPi = 3.14159265358979323846;

float wrap_angle(float a) {
  while (a > float(kPi)) a -= float(2 * kPi);
  while (a < -float(kPi)) a += float(2 * kPi);
  return a;
}

// Joint positions in the character's own frame (root at the origin, facing +z), for comparing
// two characters whose paths have drifted apart.
void character_space(const Character& c, std::vector<Vec3>* out) {
  const Quat inverse = quat_conjugate(c.root_rotation());
  const Pose& p = c.pose();
  out->resize(p.joint_count());
  for (std::size_t j = 0; j < p.joint_count(); ++j) {
    const Vec3 d{p.global_positions[j].x - c.root_position().x, p.global_positions[j].y - c.root_position().y,
                 p.global_positions[j].z - c.root_position().z};
    (*out)[j] = quat_rotate(inverse, d);
  }
}

double mean_of(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return v.empty() ? 0.0 : s / double(v.size());
}

void summary(Json& j, const char* key, const std::vector<float>& v) {
  j.begin_object(key)
      .value("mean", mean_of(v))
      .value("p50", percentile(v, 50))
      .value("p99", percentile(v, 99))
      .value("max", v.empty() ? 0.0 : double(*std::max_element(v.begin(), v.end())))
      .value("count", static_cast<unsigned long>(v.size()))
      .end_object();
}

}  // namespace

int command_play(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "%s\n"
        "Drives one character headless with a scripted pad at the model's frame rate and writes\n"
        "its motion (BVH) and per-frame figures (JSON). Basic mode needs a raw.lmm (database x and\n"
        "y); learned mode a model.lmm with decompressor, stepper and projector.\n\n"
        "  --input SCRIPT  the pad: {\"duration\": s, \"keys\": [{\"t\": s, \"stick\": [x, y],\n"
        "                  \"run\": bool, \"face\": [x, y]}, ...]} (stick interpolated, the rest held;\n"
        "                  \"face\" strafes: the character faces that way); see tools/scripts/\n"
        "  --mode M        basic (search the database) or learned (projector, stepper, decompressor)\n"
        "  --out OUT.bvh   the motion (default: none)\n"
        "  --stats OUT     per-frame figures and their summary as JSON (default: none)\n"
        "  --beside RAW    also run a basic character of RAW on the same pad and report how far this\n"
        "                  character's pose is from it (character space, cm)\n"
        "  --interval N    frames between searches/projections (default 10)\n"
        "  --halflife S    inertialization half-life in seconds (default %.2f)\n"
        "  --search M      boxes (bounding boxes, default) or brute (brute force): the same results\n"
        "  --storage D     the search index's storage: f32 (default), f16 or i8\n",
        kUsage, double(CharacterSettings{}.inertialization_halflife));
    return 0;
  }
  Options o;
  if (const int code = parse(args, &o)) return code;
  Script script;
  std::string error;
  if (!load_script(o.input, &script, &error)) {
    std::fprintf(stderr, "lmm play: %s\n", error.c_str());
    return 1;
  }
  std::optional<Model> model = load_model("play", o.model);
  if (!model) return 1;
  std::optional<Model> beside_model;
  if (!o.beside.empty() && !(beside_model = load_model("play", o.beside))) return 1;
  if (beside_model && beside_model->skeleton().names != model->skeleton().names) {
    std::fprintf(stderr, "lmm play: %s and %s have different skeletons\n", o.beside.c_str(), o.model.c_str());
    return 1;
  }
  Player player, beside;
  if (Status st = make_player(*model, o, o.mode, &player); !st) {
    std::fprintf(stderr, "lmm play: %s: %s\n", o.model.c_str(), st.message().c_str());
    return 1;
  }
  if (beside_model) {
    if (Status st = make_player(*beside_model, o, CharacterMode::Basic, &beside); !st) {
      std::fprintf(stderr, "lmm play: %s: %s\n", o.beside.c_str(), st.message().c_str());
      return 1;
    }
  }
  const Skeleton& skeleton = model->skeleton();
  const float fps = skeleton.fps > 0 ? skeleton.fps : 60.0f;
  const float dt = 1.0f / fps;
  const std::size_t frames = std::size_t(std::lround(script.duration * fps));
  const int feet[2] = {skeleton.left_toe >= 0 ? skeleton.left_toe : skeleton.left_foot,
                       skeleton.right_toe >= 0 ? skeleton.right_toe : skeleton.right_foot};
  std::vector<Pose> poses;
  std::vector<Frame> log(frames);
  poses.reserve(o.out.empty() ? 0 : frames);
  std::vector<Vec3> previous_feet(2), here, there;
  Character& c = *player.character;
  for (std::size_t f = 0; f < frames; ++f) {
    const PadInput pad = pad_at(script, double(f) / fps);
    if (Status st = c.tick(pad, dt, *player.scratch); !st) {
      std::fprintf(stderr, "lmm play: frame %zu: %s\n", f, st.message().c_str());
      return 1;
    }
    Frame& r = log[f];
    r.tick = c.stats();
    r.desired_velocity = c.desire().velocity;
    r.velocity = quat_rotate(c.root_rotation(), c.pose().root_velocity);
    r.simulation = c.simulation().position;
    r.root = c.root_position();
    r.desired_heading = heading(c.desire().rotation);
    r.heading = heading(c.root_rotation());
    const float ex = r.simulation.x - r.root.x, ez = r.simulation.z - r.root.z;
    r.trajectory_error = std::sqrt(ex * ex + ez * ez) * float(kCentimetres);
    r.facing_error = std::fabs(wrap_angle(heading(c.simulation().rotation) - r.heading)) * float(kDegreesPerRadian);
    for (int k = 0; k < 2; ++k) {
      if (feet[k] < 0 || std::size_t(feet[k]) >= c.pose().joint_count()) continue;  // no feet: no sliding
      const Vec3 p = c.pose().global_positions[std::size_t(feet[k])];
      r.contact[k] = c.pose().contacts[k] > 0.5f;
      if (f > 0) {
        const float dx = p.x - previous_feet[std::size_t(k)].x, dz = p.z - previous_feet[std::size_t(k)].z;
        r.slide[k] = std::sqrt(dx * dx + dz * dz) / dt * float(kCentimetres);
      }
      previous_feet[std::size_t(k)] = p;
    }
    if (beside.character) {
      if (Status st = beside.character->tick(pad, dt, *beside.scratch); !st) {
        std::fprintf(stderr, "lmm play: %s: frame %zu: %s\n", o.beside.c_str(), f, st.message().c_str());
        return 1;
      }
      character_space(c, &here);
      character_space(*beside.character, &there);
      double sum = 0;
      float worst = 0;
      for (std::size_t j = 1; j < here.size(); ++j) {
        const float dx = here[j].x - there[j].x, dy = here[j].y - there[j].y, dz = here[j].z - there[j].z;
        const float d = std::sqrt(dx * dx + dy * dy + dz * dz) * float(kCentimetres);
        sum += d;
        worst = std::max(worst, d);
      }
      r.pose_distance = float(sum / double(here.size() - 1));
      r.pose_distance_max = worst;
    }
    if (!o.out.empty()) poses.push_back(c.pose());
  }

  // Summaries: times, transitions, how well the character follows the pad, sliding feet.
  std::vector<float> tick_us, search_us, trajectory, facing, speed_error, slide, distance, distance_max;
  std::size_t transitions = 0, searches = 0;
  for (std::size_t f = 0; f < frames; ++f) {
    const Frame& r = log[f];
    tick_us.push_back(float(r.tick.tick_us));
    if (r.tick.searched) {
      ++searches;
      search_us.push_back(float(r.tick.search_us));
    }
    if (r.tick.transitioned) ++transitions;
    trajectory.push_back(r.trajectory_error);
    facing.push_back(r.facing_error);
    const float vx = r.velocity.x - r.desired_velocity.x, vz = r.velocity.z - r.desired_velocity.z;
    speed_error.push_back(std::sqrt(vx * vx + vz * vz));
    for (int k = 0; k < 2; ++k)
      if (f > 0 && r.contact[k] && log[f - 1].contact[k]) slide.push_back(r.slide[k]);
    if (r.pose_distance >= 0) {
      distance.push_back(r.pose_distance);
      distance_max.push_back(r.pose_distance_max);
    }
  }
  const double seconds = double(frames) / fps;
  std::printf("lmm play: %s, %s mode, '%s': %zu frames (%.1f s)\n", o.model.c_str(), character_mode_name(o.mode),
              script.name.c_str(), frames, seconds);
  std::printf("  tick: p50 %.2f us, p99 %.2f us; %zu searches, %.2f transitions/s\n", percentile(tick_us, 50),
              percentile(tick_us, 99), searches, double(transitions) / seconds);
  std::printf("  trajectory error: mean %.1f cm, max %.1f cm; facing: mean %.1f deg; foot sliding %.2f cm/s\n",
              mean_of(trajectory),
              trajectory.empty() ? 0.0 : double(*std::max_element(trajectory.begin(), trajectory.end())),
              mean_of(facing), mean_of(slide));
  if (!distance.empty()) std::printf("  pose beside %s: mean %.2f cm\n", o.beside.c_str(), mean_of(distance));

  if (!o.out.empty()) {
    const Status st = write_file_atomically(o.out, [&](std::FILE* f) {
      const BvhWriter bvh(f, skeleton, poses.size());
      for (const Pose& p : poses) bvh.frame(p);
      return Status::success();
    });
    if (!st) {
      std::fprintf(stderr, "lmm play: %s\n", st.message().c_str());
      return 1;
    }
    std::printf("wrote %s\n", o.out.c_str());
  }
  if (!o.stats.empty()) {
    Json j;
    j.begin_object()
        .value("model", o.model)
        .value("mode", character_mode_name(o.mode))
        .value("script", script.name)
        .value("input", o.input)
        .value("frames", static_cast<unsigned long>(frames))
        .value("fps", double(fps))
        .value("kernel_path", kernel_path_name(model->kernel_path()))
        .value("search_interval", o.interval)
        .value("halflife", o.halflife)
        .value("searches", static_cast<unsigned long>(searches))
        .value("transitions", static_cast<unsigned long>(transitions))
        .value("transitions_per_second", double(transitions) / seconds)
        .value("shared_bytes", shared_bytes(player, o.mode))
        .value("character_bytes", static_cast<unsigned long>(c.bytes()))
        .value("scratch_bytes", static_cast<unsigned long>(player.scratch->bytes()));
    summary(j, "tick_us", tick_us);
    summary(j, "search_us", search_us);
    summary(j, "trajectory_error_cm", trajectory);
    summary(j, "facing_error_deg", facing);
    summary(j, "velocity_error_mps", speed_error);
    summary(j, "foot_sliding_cmps", slide);
    if (!distance.empty()) {
      j.value("beside", o.beside);
      summary(j, "pose_distance_cm", distance);
      summary(j, "pose_distance_max_cm", distance_max);
    }
    j.begin_array("per_frame");
    for (std::size_t f = 0; f < frames; ++f) {
      const Frame& r = log[f];
      j.begin_object()
          .value("searched", r.tick.searched)
          .value("transitioned", r.tick.transitioned)
          .value("frame", static_cast<long long>(r.tick.frame))
          .value("search_us", r.tick.search_us)
          .value("step_us", r.tick.step_us)
          .value("pose_us", r.tick.pose_us)
          .value("tick_us", r.tick.tick_us)
          .value("desired_vx", double(r.desired_velocity.x))
          .value("desired_vz", double(r.desired_velocity.z))
          .value("vx", double(r.velocity.x))
          .value("vz", double(r.velocity.z))
          .value("desired_heading_deg", double(r.desired_heading) * kDegreesPerRadian)
          .value("heading_deg", double(r.heading) * kDegreesPerRadian)
          .value("x", double(r.root.x))
          .value("z", double(r.root.z))
          .value("trajectory_error_cm", double(r.trajectory_error))
          .value("facing_error_deg", double(r.facing_error))
          .value("left_contact", r.contact[0])
          .value("right_contact", r.contact[1])
          .value("left_slide_cmps", double(r.slide[0]))
          .value("right_slide_cmps", double(r.slide[1]));
      if (r.pose_distance >= 0) j.value("pose_distance_cm", double(r.pose_distance));
      j.end_object();
    }
    j.end_array().end_object();
    const Status st = write_file_atomically(o.stats, [&](std::FILE* f) {
      std::fprintf(f, "%s\n", j.str().c_str());
      return Status::success();
    });
    if (!st) {
      std::fprintf(stderr, "lmm play: %s\n", st.message().c_str());
      return 1;
    }
    std::printf("wrote %s\n", o.stats.c_str());
  }
  return 0;
}

}  // namespace lmm::tools
