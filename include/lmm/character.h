// One animated character: a pad drives the controller, motion matching picks the animation, and
// inertialization hides every transition. Two modes, the same output (a posed skeleton in world
// space each tick):
//   Basic:   every search_interval frames (or when the pad's desire changes) search the
//            database for the frame nearest the query, then play the database frame by frame
//            (needs a model with database x and y, raw.lmm, and a SearchIndex built from it).
//   Learned: every search_interval frames the Projector gives the (x, z) nearest the query; the
//            Stepper advances (x, z) each frame and the Decompressor turns them into the pose
//            (needs a model with those three networks; no per-frame data at all).
// Many characters share one Model (and one SearchIndex); each owns its state, sized at create().
// tick() and tick_characters() never allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>
#include "lmm/export.h"

#include "lmm/controller.h"
#include "lmm/inertialize.h"
#include "lmm/model.h"
#include "lmm/pose.h"
#include "lmm/search.h"
#include "lmm/span.h"
#include "lmm/status.h"
#include "lmm/workspace.h"

namespace lmm {

enum class CharacterMode { Basic, Learned };

// "basic", "learned".
LMM_API const char* character_mode_name(CharacterMode mode) noexcept;

// Whether `model` holds what `mode` needs (basic: database x and y; learned: decompressor,
// stepper and projector); MissingData saying what is missing otherwise.
LMM_API Status check_character_model(const Model& model, CharacterMode mode);

struct CharacterSettings {
  CharacterMode mode = CharacterMode::Basic;
  // Frames between searches (basic) or projections (learned): the reference's 0.1 s at 60 Hz.
  std::uint32_t search_interval = 10;
  // Frames the timer starts ahead after the first search (taken modulo search_interval): give a
  // crowd's characters different phases and their searches spread over the frames instead of
  // all landing on every tenth.
  std::uint32_t search_phase = 0;
  // A search also runs as soon as the desired velocity moves this far (m/s) or the desired
  // facing this far (radians) from what they were at the last search.
  float force_search_velocity = 0.5f;
  float force_search_facing = 0.5f;
  float inertialization_halflife = 0.12f;  // seconds (the reference's 0.1 s stiffness, as controller.h)
  SearchMethod search_method = SearchMethod::BoundingBoxes;
  ControllerSettings controller;
  // Fill TickStats' times (two clock reads per stage).
  bool measure_time = false;
};

// What the last tick did.
struct TickStats {
  bool searched = false;      // a search (basic) or a projection (learned) ran
  bool transitioned = false;  // and it moved to another frame / another (x, z)
  std::int64_t frame = -1;    // basic: the database frame shown
  float cost = 0.0f;          // the matcher's cost of what plays now against the last query
  // Microseconds per stage (measure_time only): the search or the projection, the stepper, the
  // decompressor (learned) or the database read (basic), and the whole tick.
  double search_us = 0, step_us = 0, pose_us = 0, tick_us = 0;
};

// Caller-owned scratch for ticking up to `max_characters` learned characters of one model at
// once with batched network calls (basic characters need only its size check). One per thread.
class LMM_API TickScratch {
 public:
  TickScratch() = default;
  TickScratch(const Model& model, std::size_t max_characters);
  std::size_t max_characters() const noexcept { return max_characters_; }
  std::size_t bytes() const noexcept;

 private:
  friend struct CharacterAccess;
  const Model* model_ = nullptr;
  std::size_t max_characters_ = 0;
  Workspace workspace_;
  std::vector<float> query_, x_, z_, x_out_, z_out_, y_;
  std::vector<std::uint32_t> rows_;
};

class LMM_API Character {
 public:
  // A character standing at `position` (world, y up) facing `heading` radians about +y (0: +z),
  // playing database frame 0 (basic) or the projection of its standing query (learned). The
  // model must outlive the character and stay where it is (it is held by address); `index`
  // (basic only) must be built from `model`, and the same holds for it.
  // MissingData when the model lacks what the mode needs.
  static Result<Character> create(const Model& model, const SearchIndex* index, const CharacterSettings& settings,
                                  const Vec3& position = {}, float heading = 0.0f);

  // One frame of `dt` seconds with pad input `pad` (scratch built for this model).
  Status tick(const PadInput& pad, float dt, TickScratch& scratch);

  // The pose shown: local transforms (joint 0 = the root in world space) and global (world).
  const Pose& pose() const noexcept { return shown_; }
  const Vec3& root_position() const noexcept { return root_position_; }
  const Quat& root_rotation() const noexcept { return root_rotation_; }
  // The controller's simulated root and what the pad asked for, this tick.
  const SimulationState& simulation() const noexcept { return simulation_; }
  const Desire& desire() const noexcept { return desire_; }
  const TickStats& stats() const noexcept { return stats_; }
  const CharacterSettings& settings() const noexcept { return settings_; }
  // Learned mode's features and latent now (empty in basic mode).
  Span<const float> features() const noexcept { return x_; }
  Span<const float> latent() const noexcept { return z_; }
  // Bytes this character owns (its state; the shared model and index are not counted).
  std::size_t bytes() const noexcept;

 private:
  friend struct CharacterAccess;
  Character() = default;
  const Model* model_ = nullptr;
  const SearchIndex* index_ = nullptr;
  CharacterSettings settings_;
  SimulationState simulation_;
  Desire desire_, desire_at_search_;
  Vec3 root_position_;
  Quat root_rotation_;
  std::int64_t frame_ = 0;
  std::uint32_t frames_since_search_ = 0;
  bool must_search_ = true;  // the next tick searches whatever the timer (first tick, end of a clip)
  bool posed_ = false;       // a pose has been shown: a transition has something to continue
  std::vector<float> x_, z_, y_, inverse_scale_;
  Pose animation_, previous_animation_, shown_;
  Inertializer inertializer_;
  TickStats stats_;
};

// Ticks `characters` (all of one model and mode) with pads[i] for characters[i]; learned
// characters share one projector call (those that project this tick), one decompressor call and
// one stepper call. InvalidArgument when the spans differ in size, the characters mix models or
// modes, or the scratch is for another model or fewer characters.
LMM_API Status tick_characters(Span<Character* const> characters, Span<const PadInput> pads, float dt,
                               TickScratch& scratch);

}  // namespace lmm
