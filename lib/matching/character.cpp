// A character's tick: controller -> (search | projection) -> pose (database row | decompressor)
// -> inertialization -> root motion -> forward kinematics -> advance (next row | stepper). The
// learned mode's networks run once per tick for all characters given (batched). See
// include/lmm/character.h.
#include "lmm/character.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include "format/model_access.h"
#include "lmm/decompress.h"
#include "lmm/matching.h"
#include "matching/matcher.h"
#include "matching/vec3.h"

namespace lmm {

const char* character_mode_name(CharacterMode mode) noexcept {
  return mode == CharacterMode::Basic ? "basic" : "learned";
}

struct CharacterAccess {
  static Status tick(Span<Character* const> characters, Span<const PadInput> pads, float dt, TickScratch& scratch);
};

namespace {

using detail::distance;

using Clock = std::chrono::steady_clock;

double microseconds(Clock::time_point a, Clock::time_point b) noexcept {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// A clock read only when the settings ask for times.
Clock::time_point now_if(bool measure) noexcept { return measure ? Clock::now() : Clock::time_point{}; }

float angle_between(const Quat& a, const Quat& b) noexcept {
  const Vec3 r = quat_to_rotation_vector(quat_mul(a, quat_conjugate(b)));
  return std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
}

// The matcher's squared normalised distance between two feature vectors.
float matcher_cost(const float* a, const float* b, const std::vector<float>& inverse_scale) noexcept {
  float cost = 0.0f;
  for (std::size_t i = 0; i < inverse_scale.size(); ++i) {
    const float d = (a[i] - b[i]) * inverse_scale[i];
    cost += d * d;
  }
  return cost;
}

// One past the last frame of the clip holding `frame` (the database's end if none does).
std::uint32_t clip_end(const DatabaseInfo& db, std::int64_t frame) noexcept {
  for (const Clip& c : db.clips)
    if (frame >= c.start && frame < c.end) return c.end;
  return db.frames;
}

Status missing(const char* what, CharacterMode mode) {
  return Status(ErrorCode::MissingData,
                std::string("the model has no ") + what + ", which " + character_mode_name(mode) + " mode needs");
}

}  // namespace

Status check_character_model(const Model& model, CharacterMode mode) {
  if (mode == CharacterMode::Basic) {
    if (!model.database().x.present) return missing("database features x", mode);
    if (!model.database().y.present) return missing("database poses y (a raw.lmm)", mode);
    return Status::success();
  }
  if (!model.network(NetworkRole::Decompressor)) return missing("decompressor", mode);
  if (!model.network(NetworkRole::Stepper)) return missing("stepper", mode);
  if (!model.network(NetworkRole::Projector)) return missing("projector", mode);
  return Status::success();
}

TickScratch::TickScratch(const Model& model, std::size_t max_characters)
    : model_(&model),
      max_characters_(max_characters),
      workspace_(model, std::max<std::size_t>(1, max_characters)),
      query_(max_characters * model.feature_size()),
      x_(max_characters * model.feature_size()),
      z_(max_characters * model.latent_size()),
      x_out_(max_characters * model.feature_size()),
      z_out_(max_characters * model.latent_size()),
      y_(max_characters * model.pose_size()),
      rows_(max_characters) {}

std::size_t TickScratch::bytes() const noexcept {
  return workspace_.bytes() +
         (query_.capacity() + x_.capacity() + z_.capacity() + x_out_.capacity() + z_out_.capacity() + y_.capacity()) *
             sizeof(float) +
         rows_.capacity() * sizeof(std::uint32_t);
}

Result<Character> Character::create(const Model& model, const SearchIndex* index, const CharacterSettings& settings,
                                    const Vec3& position, float heading) {
  const CharacterMode mode = settings.mode;
  if (settings.search_interval == 0)
    return Status(ErrorCode::InvalidArgument, "character: search_interval must be at least 1 frame");
  if (!(settings.inertialization_halflife > 0.0f) || !std::isfinite(position.x) || !std::isfinite(position.y) ||
      !std::isfinite(position.z) || !std::isfinite(heading))
    return Status(ErrorCode::InvalidArgument,
                  "character: the half-life must be positive and the position and heading finite");
  const Skeleton& skeleton = model.skeleton();
  Character c;
  c.model_ = &model;
  c.settings_ = settings;
  if (Status st = check_character_model(model, mode); !st) return Status(st.code(), "character: " + st.message());
  if (mode == CharacterMode::Basic) {
    if (!index) return Status(ErrorCode::InvalidArgument, "character: basic mode needs a SearchIndex of the model");
    if (index->frames() != model.database().frames || index->feature_size() != model.feature_size())
      return Status(ErrorCode::InvalidArgument, "character: the SearchIndex was built from another database");
    c.index_ = index;
    c.y_.resize(model.pose_size());
  } else {
    const fb::Network* projector =
        detail::ModelAccess::impl(model).network_by_role[static_cast<int>(NetworkRole::Projector)];
    c.x_.assign(model.feature_size(), 0.0f);
    c.z_.assign(model.latent_size(), 0.0f);
    // The projector's input normalisation is the database's per-segment deviation: with the
    // table's weights it is the matcher's scale, as the basic mode's index computes it.
    c.inverse_scale_.resize(model.feature_size());
    Status st = detail::matcher_weights(model.x_layout(), "character", c.inverse_scale_);
    if (!st) return st;
    const auto* std_dev = projector->input_std();
    if (!std_dev || std_dev->size() != model.feature_size())
      return Status(ErrorCode::InvalidModel, "character: the projector has no input normalisation of x");
    for (std::size_t i = 0; i < c.inverse_scale_.size(); ++i) c.inverse_scale_[i] /= std_dev->Get(i);
  }
  const float half = heading * 0.5f;
  c.root_position_ = position;
  c.root_rotation_ = Quat{std::cos(half), 0.0f, std::sin(half), 0.0f};
  c.simulation_.position = position;
  c.simulation_.rotation = c.root_rotation_;
  c.desire_.rotation = c.desire_at_search_.rotation = c.root_rotation_;
  c.animation_ = Pose(skeleton);
  c.previous_animation_ = Pose(skeleton);
  c.shown_ = Pose(skeleton);
  c.inertializer_ = Inertializer(skeleton.joint_count());
  return c;
}

std::size_t Character::bytes() const noexcept {
  auto pose_bytes = [](const Pose& p) {
    return (p.local_rotations.capacity() + p.global_rotations.capacity()) * sizeof(Quat) +
           (p.local_positions.capacity() + p.global_positions.capacity() + p.local_velocities.capacity() +
            p.local_angular_velocities.capacity()) *
               sizeof(Vec3);
  };
  return sizeof(Character) +
         (x_.capacity() + z_.capacity() + y_.capacity() + inverse_scale_.capacity()) * sizeof(float) +
         pose_bytes(animation_) + pose_bytes(previous_animation_) + pose_bytes(shown_) +
         inertializer_.joint_count() * 4 * sizeof(Vec3);
}

Status Character::tick(const PadInput& pad, float dt, TickScratch& scratch) {
  Character* self = this;
  return CharacterAccess::tick(Span<Character* const>(&self, 1), Span<const PadInput>(&pad, 1), dt, scratch);
}

Status tick_characters(Span<Character* const> characters, Span<const PadInput> pads, float dt, TickScratch& scratch) {
  return CharacterAccess::tick(characters, pads, dt, scratch);
}

Status CharacterAccess::tick(Span<Character* const> cs, Span<const PadInput> pads, float dt, TickScratch& scratch) {
  const std::size_t n = cs.size();
  if (pads.size() != n) return Status(ErrorCode::InvalidArgument, "tick: one pad per character");
  if (n == 0) return Status::success();
  if (!(dt > 0.0f) || !std::isfinite(dt)) return Status(ErrorCode::InvalidArgument, "tick: dt must be positive");
  const Model& model = *cs[0]->model_;
  const CharacterMode mode = cs[0]->settings_.mode;
  for (const Character* c : cs)
    if (!c || c->model_ != &model || c->settings_.mode != mode)
      return Status(ErrorCode::InvalidArgument, "tick: the characters must share one model and one mode");
  if (scratch.model_ != &model || scratch.max_characters_ < n)
    return Status(ErrorCode::InvalidArgument, "tick: the scratch is for another model or fewer characters (" +
                                                  std::to_string(scratch.max_characters_) + ")");
  const bool measure = cs[0]->settings_.measure_time;
  const std::size_t F = model.feature_size(), Z = model.latent_size(), P = model.pose_size();
  const Clock::time_point start = now_if(measure);

  // The controller, and who searches this tick.
  std::size_t searching = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Character& c = *cs[i];
    c.stats_ = TickStats{};
    c.desire_ = desired(pads[i], c.simulation_, c.settings_.controller);
    simulate(c.simulation_, c.desire_, c.settings_.controller, dt);
    const bool changed =
        distance(c.desire_.velocity, c.desire_at_search_.velocity) > c.settings_.force_search_velocity ||
        angle_between(c.desire_.rotation, c.desire_at_search_.rotation) > c.settings_.force_search_facing;
    c.stats_.searched = c.must_search_ || changed || c.frames_since_search_ + 1 >= c.settings_.search_interval;
    if (c.stats_.searched) scratch.rows_[searching++] = std::uint32_t(i);
  }

  // Search (basic) or project (learned) for those that do.
  const Clock::time_point searched = now_if(measure);
  for (std::size_t r = 0; r < searching; ++r) {
    Character& c = *cs[scratch.rows_[r]];
    const Trajectory trajectory = predict(c.simulation_, c.desire_, c.settings_.controller);
    float* query = scratch.query_.data() + r * F;
    Span<const float> current = mode == CharacterMode::Basic ? Span<const float>(scratch.x_.data(), F) : c.x_;
    if (mode == CharacterMode::Basic) {
      if (Status st = database_features(model, std::uint32_t(c.frame_), Span<float>(scratch.x_.data(), F)); !st)
        return st;
    }
    if (Status st = build_query(model, current, trajectory, c.root_position_, c.root_rotation_, Span<float>(query, F));
        !st)
      return st;
    if (mode == CharacterMode::Basic) {
      SearchQuery q;
      q.features = Span<const float>(query, F);
      q.current_frame = c.must_search_ ? -1 : c.frame_;
      SearchResult result;
      if (Status st = search(*c.index_, q, c.settings_.search_method, result); !st) return st;
      c.stats_.cost = result.cost;
      if (result.frame >= 0 && result.frame != c.frame_) {
        c.frame_ = result.frame;
        c.stats_.transitioned = true;
      } else if (result.frame < 0) {
        return Status(ErrorCode::MissingData, "tick: the database has no searchable frame");
      }
    }
  }
  if (mode == CharacterMode::Learned && searching > 0) {
    if (Status st = project_batch(model, searching, Span<const float>(scratch.query_.data(), searching * F),
                                  scratch.workspace_, Span<float>(scratch.x_out_.data(), searching * F),
                                  Span<float>(scratch.z_out_.data(), searching * Z));
        !st)
      return st;
    for (std::size_t r = 0; r < searching; ++r) {
      Character& c = *cs[scratch.rows_[r]];
      const float* query = scratch.query_.data() + r * F;
      const float* x_new = scratch.x_out_.data() + r * F;
      const float cost_new = matcher_cost(query, x_new, c.inverse_scale_);
      const float cost_now = matcher_cost(query, c.x_.data(), c.inverse_scale_);
      c.stats_.cost = cost_now;
      if (c.must_search_ || cost_new < cost_now) {
        std::memcpy(c.x_.data(), x_new, F * sizeof(float));
        std::memcpy(c.z_.data(), scratch.z_out_.data() + r * Z, Z * sizeof(float));
        c.stats_.transitioned = true;
        c.stats_.cost = cost_new;
      }
    }
  }
  for (std::size_t r = 0; r < searching; ++r) {
    Character& c = *cs[scratch.rows_[r]];
    c.frames_since_search_ = c.posed_ ? 0 : c.settings_.search_phase % c.settings_.search_interval;
    c.desire_at_search_ = c.desire_;
  }
  for (Character* c : cs)
    if (!c->stats_.searched) ++c->frames_since_search_;

  // The animation's pose this frame.
  const Clock::time_point posed = now_if(measure);
  if (mode == CharacterMode::Learned) {
    for (std::size_t i = 0; i < n; ++i) {
      std::memcpy(scratch.x_.data() + i * F, cs[i]->x_.data(), F * sizeof(float));
      std::memcpy(scratch.z_.data() + i * Z, cs[i]->z_.data(), Z * sizeof(float));
    }
    if (Status st = decompress_batch(model, n, Span<const float>(scratch.x_.data(), n * F),
                                     Span<const float>(scratch.z_.data(), n * Z), scratch.workspace_,
                                     Span<float>(scratch.y_.data(), n * P));
        !st)
      return st;
  }
  for (std::size_t i = 0; i < n; ++i) {
    Character& c = *cs[i];
    Span<const float> y(scratch.y_.data() + i * P, P);
    if (mode == CharacterMode::Basic) {
      if (Status st = lookup_raw_frame(model, std::uint32_t(c.frame_), c.y_); !st) return st;
      y = c.y_;
      c.stats_.frame = c.frame_;
    }
    if (Status st = decode_local_pose(model, y, c.animation_); !st) return st;
    // The first pose of a character has nothing to continue.
    if (c.stats_.transitioned && c.posed_) {
      if (Status st = c.inertializer_.transition(c.previous_animation_, c.animation_); !st) return st;
    }
    if (Status st = c.inertializer_.update(c.animation_, c.settings_.inertialization_halflife, dt, c.shown_); !st)
      return st;
    c.shown_.local_positions[0] = c.root_position_;
    c.shown_.local_rotations[0] = c.root_rotation_;
    forward_kinematics(model.skeleton().parents, c.shown_);
    integrate_root(c.root_position_, c.root_rotation_, c.shown_.root_velocity, c.shown_.root_angular_velocity, dt);
    std::swap(c.previous_animation_, c.animation_);
    c.must_search_ = false;
    c.posed_ = true;
  }

  // On to the next frame: the database's next row, or the stepper.
  const Clock::time_point stepped = now_if(measure);
  if (mode == CharacterMode::Basic) {
    const DatabaseInfo& db = model.database();
    for (Character* c : cs) {
      if (std::uint32_t(c->frame_ + 1) < clip_end(db, c->frame_)) {
        ++c->frame_;
      } else {
        c->must_search_ = true;  // the clip ends here: the next tick must move elsewhere
      }
    }
  } else {
    if (Status st = step_batch(model, n, Span<const float>(scratch.x_.data(), n * F),
                               Span<const float>(scratch.z_.data(), n * Z), scratch.workspace_,
                               Span<float>(scratch.x_.data(), n * F), Span<float>(scratch.z_.data(), n * Z));
        !st)
      return st;
    for (std::size_t i = 0; i < n; ++i) {
      std::memcpy(cs[i]->x_.data(), scratch.x_.data() + i * F, F * sizeof(float));
      std::memcpy(cs[i]->z_.data(), scratch.z_.data() + i * Z, Z * sizeof(float));
    }
  }
  if (measure) {
    const Clock::time_point end = Clock::now();
    for (Character* c : cs) {
      c->stats_.search_us = c->stats_.searched ? microseconds(searched, posed) : 0.0;
      c->stats_.pose_us = microseconds(posed, stepped);
      c->stats_.step_us = microseconds(stepped, end);
      c->stats_.tick_us = microseconds(start, end);
    }
  }
  return Status::success();
}

}  // namespace lmm
