// What an engine component needs of a Model: an empty one to hold, reloading into it by move
// assignment, and loading from a buffer the engine keeps (borrowed, verified in place).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "lmm/lmm.h"
#include "lmm/version.h"
#include "test_util.h"

namespace lmm {
namespace {

using test::load_spec;
using test::small_spec;

void expect_empty_refused(const Status& s) {
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << s.message();
  EXPECT_NE(s.message().find("the model is empty"), std::string::npos) << s.message();
}

// 64-byte aligned copy of `bytes`, offset by `shift` bytes (0: aligned).
struct Buffer {
  std::vector<std::uint8_t> storage;
  std::uint8_t* data = nullptr;
  Buffer(const std::vector<std::uint8_t>& bytes, std::size_t shift) : storage(bytes.size() + 128) {
    const auto address = reinterpret_cast<std::uintptr_t>(storage.data());
    data = storage.data() + (64 - address % 64) % 64 + shift;
    std::memcpy(data, bytes.data(), bytes.size());
  }
};

TEST(Engine, VersionMatchesTheHeaders) {
  const Version v = version();
  EXPECT_EQ(v.major, LMM_VERSION_MAJOR);
  EXPECT_EQ(v.minor, LMM_VERSION_MINOR);
  EXPECT_EQ(v.patch, LMM_VERSION_PATCH);
  EXPECT_STREQ(version_string(), LMM_VERSION_STRING);
  EXPECT_EQ(std::to_string(v.major) + "." + std::to_string(v.minor) + "." + std::to_string(v.patch), version_string());
}

TEST(Engine, AnEmptyModelDescribesNothingAndEveryCallRefusesIt) {
  Model m;
  EXPECT_TRUE(m.empty());
  EXPECT_EQ(m.format_version(), 0u);
  EXPECT_EQ(m.feature_size(), 0u);
  EXPECT_EQ(m.pose_size(), 0u);
  EXPECT_EQ(m.latent_size(), 0u);
  EXPECT_EQ(m.skeleton().joint_count(), 0u);
  EXPECT_TRUE(m.networks().empty());
  EXPECT_EQ(m.network(NetworkRole::Decompressor), nullptr);
  EXPECT_FALSE(m.database().present);
  EXPECT_EQ(m.file_bytes(), 0u);
  EXPECT_EQ(m.packed_bytes(), 0u);
  EXPECT_TRUE(m.producer().empty());
  EXPECT_TRUE(m.metadata().empty());

  Workspace ws(m, 4);
  std::vector<float> none;
  Span<const float> in(none.data(), 0);
  Span<float> out(none.data(), 0);
  const std::uint32_t frame = 0;
  expect_empty_refused(decompress(m, in, in, ws, out));
  expect_empty_refused(decompress_frame(m, 0, ws, out));
  expect_empty_refused(decompress_batch(m, 1, in, in, ws, out));
  expect_empty_refused(decompress_frames(m, Span<const std::uint32_t>(&frame, 1), ws, out));
  expect_empty_refused(evaluate_network(m, NetworkRole::Decompressor, in, ws, out));
  expect_empty_refused(database_features(m, 0, out));
  expect_empty_refused(database_latent(m, 0, out));
  expect_empty_refused(lookup_raw_frame(m, 0, out));
  Pose pose;
  expect_empty_refused(decode_pose(m, in, pose));
  expect_empty_refused(decode_local_pose(m, in, pose));
  expect_empty_refused(step(m, in, in, ws, out, out));
  expect_empty_refused(project(m, in, ws, out, out));
  expect_empty_refused(reference_evaluate(m, NetworkRole::Decompressor, in, out));
  auto index = SearchIndex::build(m);
  ASSERT_FALSE(index.ok());
  expect_empty_refused(index.status());
  EXPECT_FALSE(check_character_model(m, CharacterMode::Basic).ok());
  EXPECT_FALSE(check_character_model(m, CharacterMode::Learned).ok());
}

TEST(Engine, AHeldModelReloadsByMoveAssignment) {
  Model held;  // an engine component's member
  auto first = load_spec(small_spec(1, 4, 3, {16}, 5));
  ASSERT_TRUE(first.ok()) << first.status().message();
  held = std::move(*first);
  EXPECT_FALSE(held.empty());
  EXPECT_TRUE(first->empty()) << "a moved-from model is empty";
  EXPECT_EQ(held.skeleton().joint_count(), 4u);
  Workspace ws(held);
  std::vector<float> y(held.pose_size());
  ASSERT_TRUE(decompress_frame(held, 2, ws, y).ok());

  // Hot reload: another file, other sizes, into the same object.
  auto second = load_spec(small_spec(2, 6, 5, {24, 12}, 9));
  ASSERT_TRUE(second.ok()) << second.status().message();
  held = std::move(*second);
  EXPECT_EQ(held.skeleton().joint_count(), 6u);
  EXPECT_EQ(held.latent_size(), 5u);
  EXPECT_EQ(held.database().frames, 9u);
  // The old workspace is too small for the new model's widest layer: refused, not overrun.
  y.assign(held.pose_size(), 0.0f);
  EXPECT_EQ(decompress_frame(held, 8, ws, y).code(), ErrorCode::WorkspaceTooSmall);
  Workspace ws2(held);
  ASSERT_TRUE(decompress_frame(held, 8, ws2, y).ok());

  Model other(std::move(held));
  EXPECT_TRUE(held.empty());  // NOLINT(bugprone-use-after-move): what a moved-from model is, is the point
  EXPECT_EQ(other.database().frames, 9u);
  held = std::move(other);  // and back
  EXPECT_FALSE(held.empty());
}

TEST(Engine, ABorrowedBufferIsVerifiedAndReadInPlace) {
  tools::ModelSpec spec = small_spec(3, 5, 4, {16, 8}, 7);
  const float marker = 1234.5678f;  // frame 0's first feature: a value found nowhere else in the file
  spec.db_x->f32[0] = marker;
  const std::vector<std::uint8_t> bytes = tools::serialize(spec);
  Buffer aligned(bytes, 0);
  auto borrowed = Model::load_borrowed(Span<const std::uint8_t>(aligned.data, bytes.size()), {}, "pak:hero.lmm");
  ASSERT_TRUE(borrowed.ok()) << borrowed.status().message();
  auto copied = load_spec(spec);
  ASSERT_TRUE(copied.ok());
  EXPECT_EQ(borrowed->file_bytes(), bytes.size());

  Workspace wb(*borrowed), wc(*copied);
  std::vector<float> yb(borrowed->pose_size()), yc(copied->pose_size());
  for (std::uint32_t f = 0; f < 7; ++f) {
    ASSERT_TRUE(decompress_frame(*borrowed, f, wb, yb).ok());
    ASSERT_TRUE(decompress_frame(*copied, f, wc, yc).ok());
    EXPECT_EQ(yb, yc) << "frame " << f;
  }
  // In place: the database is read from the caller's bytes. Flip a stored feature there and the
  // borrowed model sees it (the copy does not). (Callers must not do this: it shows no copy.)
  std::vector<float> xb(borrowed->feature_size()), xc(copied->feature_size());
  ASSERT_TRUE(database_features(*borrowed, 0, xb).ok());
  ASSERT_TRUE(database_features(*copied, 0, xc).ok());
  ASSERT_EQ(xb, xc);
  ASSERT_EQ(xb[0], marker);
  std::size_t at = bytes.size();
  for (std::size_t i = 0; i + sizeof(float) <= bytes.size(); ++i) {
    float value = 0.0f;
    std::memcpy(&value, aligned.data + i, sizeof value);
    if (value == marker) {
      at = i;
      break;
    }
  }
  ASSERT_LT(at, bytes.size()) << "the first feature's value is not in the file";
  const float changed = marker + 1.0f;
  std::memcpy(aligned.data + at, &changed, sizeof changed);
  ASSERT_TRUE(database_features(*borrowed, 0, xb).ok());
  EXPECT_EQ(xb[0], changed);
  EXPECT_EQ(xc[0], marker);
}

TEST(Engine, ABorrowedBufferMustBeAlignedAndWhole) {
  const std::vector<std::uint8_t> bytes = tools::serialize(small_spec());
  Buffer off(bytes, 8);
  auto m = Model::load_borrowed(Span<const std::uint8_t>(off.data, bytes.size()), {}, "pak:x.lmm");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(m.status().message().find("pak:x.lmm"), std::string::npos);
  EXPECT_NE(m.status().message().find("64-byte boundary"), std::string::npos);

  Buffer aligned(bytes, 0);
  auto cut = Model::load_borrowed(Span<const std::uint8_t>(aligned.data, bytes.size() - 3));
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.status().code(), ErrorCode::Truncated);
  aligned.data[9] ^= 0x20;  // the identifier
  auto wrong = Model::load_borrowed(Span<const std::uint8_t>(aligned.data, bytes.size()));
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.status().code(), ErrorCode::WrongIdentifier);
  auto empty = Model::load_borrowed(Span<const std::uint8_t>());
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), ErrorCode::Truncated);
}

// An engine's allocator: counts what lmm takes and gives back, and can be made to refuse.
struct CountingAllocator {
  std::size_t allocations = 0, deallocations = 0, outstanding_bytes = 0;
  bool refuse = false;
  static void* allocate(void* user, std::size_t bytes, std::size_t alignment) {
    auto* self = static_cast<CountingAllocator*>(user);
    EXPECT_EQ(bytes % alignment, 0u);
    if (self->refuse) return nullptr;
    ++self->allocations;
    self->outstanding_bytes += bytes;
    return test_aligned_alloc(alignment, bytes);
  }
  static void deallocate(void* user, void* memory, std::size_t bytes) {
    auto* self = static_cast<CountingAllocator*>(user);
    ++self->deallocations;
    self->outstanding_bytes -= bytes;
    test_aligned_free(memory);
  }
  Allocator hook() { return Allocator{allocate, deallocate, this}; }
  static void* test_aligned_alloc(std::size_t alignment, std::size_t bytes) {
    // A plain malloc'd block, aligned by hand: what an engine's allocator might do.
    void* raw = std::malloc(bytes + alignment + sizeof(void*));
    if (raw == nullptr) return nullptr;
    const auto base = reinterpret_cast<std::uintptr_t>(raw) + sizeof(void*);
    auto* aligned = reinterpret_cast<void**>((base + alignment - 1) / alignment * alignment);
    aligned[-1] = raw;
    return aligned;
  }
  static void test_aligned_free(void* p) { std::free(static_cast<void**>(p)[-1]); }
};

// Restores the default allocator when a test ends, passed or not.
struct DefaultAllocatorAfter {
  ~DefaultAllocatorAfter() { (void)set_allocator(Allocator{}); }
};

TEST(Engine, LargeBuffersComeFromTheInstalledAllocatorAndGoBackToIt) {
  DefaultAllocatorAfter restore;
  CountingAllocator engine;
  ASSERT_TRUE(set_allocator(engine.hook()).ok());
  EXPECT_EQ(current_allocator().user, &engine);
  {
    auto m = load_spec(small_spec(4, 5, 4, {32}, 40));
    ASSERT_TRUE(m.ok()) << m.status().message();
    const std::size_t after_load = engine.allocations;
    EXPECT_GE(after_load, 2u) << "the file's copy and the repacked weights";
    EXPECT_GE(engine.outstanding_bytes, m->file_bytes() + m->packed_bytes());
    Workspace ws(*m, 8);
    EXPECT_EQ(engine.allocations, after_load + 1);
    auto index = SearchIndex::build(*m);
    ASSERT_TRUE(index.ok()) << index.status().message();
    EXPECT_GT(engine.allocations, after_load + 1);
    std::vector<float> y(m->pose_size());
    ASSERT_TRUE(decompress_frame(*m, 3, ws, y).ok());

    // Installing another allocator (here: the default) does not change where this memory goes.
    ASSERT_TRUE(set_allocator(Allocator{}).ok());
    EXPECT_EQ(current_allocator().allocate, nullptr);
  }
  EXPECT_EQ(engine.deallocations, engine.allocations);
  EXPECT_EQ(engine.outstanding_bytes, 0u);
}

TEST(Engine, AnAllocatorThatRefusesMakesCallsFailNotCrash) {
  DefaultAllocatorAfter restore;
  const std::vector<std::uint8_t> bytes = tools::serialize(small_spec(5, 4, 3, {16}, 6));
  auto loaded = Model::load_memory(Span<const std::uint8_t>(bytes.data(), bytes.size()));
  ASSERT_TRUE(loaded.ok());
  CountingAllocator engine;
  engine.refuse = true;
  ASSERT_TRUE(set_allocator(engine.hook()).ok());
  auto m = Model::load_memory(Span<const std::uint8_t>(bytes.data(), bytes.size()), {}, "budget.lmm");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), ErrorCode::IoError);
  EXPECT_NE(m.status().message().find("out of memory"), std::string::npos) << m.status().message();
  Workspace ws(*loaded);
  EXPECT_EQ(ws.max_batch(), 0u);
  std::vector<float> y(loaded->pose_size());
  EXPECT_EQ(decompress_frame(*loaded, 0, ws, y).code(), ErrorCode::WorkspaceTooSmall);
  EXPECT_EQ(engine.allocations, 0u);
}

TEST(Engine, AnAllocatorNeedsBothFunctions) {
  DefaultAllocatorAfter restore;
  CountingAllocator engine;
  Allocator half = engine.hook();
  half.deallocate = nullptr;
  const Status s = set_allocator(half);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(current_allocator().allocate, nullptr) << "a refused allocator is not installed";
}

}  // namespace
}  // namespace lmm
