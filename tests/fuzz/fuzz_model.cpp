// The libFuzzer harness of everything a model file reaches: load_memory (the FlatBuffers verifier
// and the semantic validation), then, on what loads, every network on zeros and on the database's
// rows, decompress_frames and decode_pose on the first, middle and last frames, the raw lookup,
// the Stepper and Projector, a matching search, and characters ticking in both modes. The
// runtime promises that nothing here crashes or reads out of bounds (ASan + UBSan catch it), that
// a failure is a Status with a message, and that an ok result is finite: the harness traps where
// one of those does not hold. Built by ./run fuzz with clang's libFuzzer; replay_main.cpp runs the
// same function over the seed corpus and tests/fuzz/regressions in every ./run test.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "lmm/lmm.h"
#include "lmm/micro.h"

namespace {

// A broken promise: print it and stop, so that the fuzzer keeps the input that broke it.
void broken(const char* what, const lmm::Status& st) {
  std::fprintf(stderr, "fuzz_model: %s: %s\n", what, st.to_string().c_str());
  std::abort();
}

// A call may fail, but then with a message; where it succeeds its outputs must be finite.
bool holds(const char* what, const lmm::Status& st, const std::vector<float>& out) {
  if (!st) {
    if (st.message().empty()) broken(what, st);
    return false;
  }
  for (float v : out)
    if (!std::isfinite(v)) broken(what, lmm::Status(lmm::ErrorCode::NonFinite, "an ok result holds NaN or inf"));
  return true;
}

void decode(const lmm::Model& m, const std::vector<float>& y) {
  lmm::Pose pose(m.skeleton());
  (void)holds("decode_pose", lmm::decode_pose(m, y, pose), {});
}

void run_networks(const lmm::Model& m, lmm::Workspace& ws) {
  for (const lmm::NetworkInfo& net : m.networks()) {
    std::vector<float> in(net.inputs(), 0.0f), out(net.outputs());
    (void)holds("evaluate_network", lmm::evaluate_network(m, net.role, in, ws, out), out);
  }
  std::vector<float> x(m.feature_size(), 0.0f), z(m.latent_size(), 0.0f), y(m.pose_size());
  if (m.network(lmm::NetworkRole::Decompressor) && holds("decompress", lmm::decompress(m, x, z, ws, y), y))
    decode(m, y);
  std::vector<float> xn(x.size()), zn(z.size());
  if (m.network(lmm::NetworkRole::Stepper)) {
    lmm::Status st = lmm::step(m, x, z, ws, xn, zn);
    (void)(holds("step x", st, xn) && holds("step z", st, zn));
  }
  if (m.network(lmm::NetworkRole::Projector)) {
    lmm::Status st = lmm::project(m, x, ws, xn, zn);
    (void)(holds("project x", st, xn) && holds("project z", st, zn));
  }
}

// A few frames of a character in `mode` (create refuses a model that lacks what the mode needs).
void play(const lmm::Model& m, const lmm::SearchIndex* index, lmm::CharacterMode mode) {
  lmm::CharacterSettings settings;
  settings.mode = mode;
  auto c = lmm::Character::create(m, index, settings);
  if (!c) {
    (void)holds("Character::create", c.status(), {});
    return;
  }
  lmm::TickScratch scratch(m, 1);
  lmm::PadInput pad;
  pad.stick_x = 1.0f;
  for (int f = 0; f < 3; ++f) {
    pad.run = f == 1;
    if (!holds("tick", c->tick(pad, 1.0f / 60, scratch), {})) return;
  }
}

void run_database(const lmm::Model& m, lmm::Workspace& ws) {
  const lmm::DatabaseInfo& db = m.database();
  if (!db.present || db.frames == 0) return;
  const std::uint32_t frames[] = {0, db.frames / 2, db.frames - 1, db.frames};  // the last one is past the end
  std::vector<float> x(m.feature_size()), z(m.latent_size()), y(m.pose_size());
  for (std::uint32_t f : frames) {
    (void)holds("database_features", lmm::database_features(m, f, x), x);
    (void)holds("database_latent", lmm::database_latent(m, f, z), z);
    if (holds("decompress_frame", lmm::decompress_frame(m, f, ws, y), y)) decode(m, y);
    if (holds("lookup_raw_frame", lmm::lookup_raw_frame(m, f, y), y)) decode(m, y);
  }
  std::vector<float> batch(std::size_t(4) * m.pose_size());
  (void)holds("decompress_frames", lmm::decompress_frames(m, frames, ws, batch), batch);

  play(m, nullptr, lmm::CharacterMode::Learned);
  auto index = lmm::SearchIndex::build(m);
  if (!index) {
    (void)holds("SearchIndex::build", index.status(), {});
    return;
  }
  play(m, &*index, lmm::CharacterMode::Basic);
  std::vector<float> query(m.feature_size(), 0.0f);
  if (db.x.present) (void)lmm::database_features(m, 0, query);
  for (lmm::SearchMethod method : {lmm::SearchMethod::BruteForce, lmm::SearchMethod::BoundingBoxes}) {
    lmm::SearchQuery q;
    q.features = query;
    lmm::SearchResult r;
    const lmm::Status st = lmm::search(*index, q, method, r);
    if (holds("search", st, {r.cost}) && r.frame >= std::int64_t(db.frames))
      broken("search", lmm::Status(lmm::ErrorCode::OutOfRange, "a frame past the database"));
  }
}

// The micro runtime on the same bytes (in a 4-byte-aligned copy, as a flash array is): its loader
// must accept whatever the full one did, and what it accepts must run without reading out of
// bounds, failing with a message or giving finite outputs.
void run_micro(const std::uint8_t* data, std::size_t size, bool full_loaded) {
  std::vector<std::uint32_t> words((size + 3) / 4);
  if (size > 0) std::memcpy(words.data(), data, size);
  lmm::micro::Model m;
  const lmm::micro::Error e =
      lmm::micro::load(lmm::Span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(words.data()), size), &m);
  if (!e.ok()) {
    if (full_loaded) broken("micro::load refuses what Model::load_memory accepts", lmm::Status(e.code, e.message));
    return;
  }
  std::vector<float> ws(lmm::micro::workspace_floats(m));
  auto check = [](const char* what, const lmm::micro::Error& r, const std::vector<float>& out) {
    (void)holds(what, r.ok() ? lmm::Status() : lmm::Status(r.code, r.message), out);
  };
  for (int role = 0; role < lmm::kNetworkRoleCount; ++role) {
    if (!m.has(static_cast<lmm::NetworkRole>(role))) continue;
    const lmm::micro::NetworkShape shape = lmm::micro::network_shape(m, static_cast<lmm::NetworkRole>(role));
    std::vector<float> in(shape.inputs, 0.0f), out(shape.outputs);
    check("micro::evaluate", lmm::micro::evaluate(m, static_cast<lmm::NetworkRole>(role), in, out, ws), out);
  }
  std::vector<lmm::micro::Transform> joints(m.joint_count);
  std::vector<float> y(m.pose_size, 0.0f);
  (void)lmm::micro::decode_pose(m, y, joints);
  if (!m.has(lmm::NetworkRole::Decompressor) || m.frames == 0) return;
  for (std::uint32_t f : {0u, m.frames / 2, m.frames - 1, m.frames}) {
    const lmm::micro::Error r = lmm::micro::decompress_frame(m, f, y, ws);
    check("micro::decompress_frame", r, y);
    if (r.ok()) (void)lmm::micro::decode_pose(m, y, joints);
  }
}

}  // namespace

// Inputs that loaded as models, for replay_main.cpp (which checks that the seeds all do).
extern "C" {
std::size_t lmm_fuzz_loaded = 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto model = lmm::Model::load_memory(lmm::Span<const std::uint8_t>(data, size), {}, "fuzz");
  run_micro(data, size, model.ok());
  if (!model) {
    (void)holds("load_memory", model.status(), {});
    return 0;
  }
  ++lmm_fuzz_loaded;
  const lmm::Model& m = *model;
  lmm::Workspace ws(m, 4);
  run_networks(m, ws);
  run_database(m, ws);
  return 0;
}
