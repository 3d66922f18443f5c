// The bounds of a sane model. The loader refuses a file outside them with a message naming the
// field: within them every size, sum and product the runtime computes fits its integer type, an
// int8 dot product stays exact in int32, and the work a tool does stays proportional to the
// file (a 4 MB file of 80,000 layout segments or a 32,000-joint chain took seconds and hundreds
// of megabytes before these). Real models are far inside: LaFAN1's 23 joints, 338 pose values,
// 15 segments, 512-wide layers.
#pragma once

#include <cstdint>

#include "kernels/int8_rules.h"

namespace lmm::detail {

// x, y and z, and each layer's inputs and outputs.
constexpr std::uint32_t kMaxVectorSize = 65536;
constexpr std::uint32_t kMaxJoints = 4096;
constexpr std::uint32_t kMaxSegments = 4096;  // per layout
constexpr std::uint32_t kMaxLayers = 64;      // per network
// Bits of one latent value stored at a key (LatentKeys.bits): a value spans at most two bytes.
constexpr std::uint32_t kMaxKeyBits = 8;
// A latent value at a key spans offset .. offset + scale * (2^bits - 1): both ends within this
// magnitude, so interpolating (weights within [-1, 2]) and normalising stay finite in float32.
constexpr float kMaxLatentMagnitude = 1e6f;
// A pose correction's scales (per frame, per value): their product times 127 stays far inside
// float32 (pose values are metres, rotation-matrix entries and velocities).
constexpr float kMaxCorrectionScale = 1e4f;
// Scales and standard deviations (database columns, int8 weight rows and activations, network
// inputs and outputs), and the magnitude of the means and offsets that go with them. Within these
// an int8 layer's sum (below 2^31) times a weight scale times an activation scale stays below 1e33,
// a stored value (offset + scale * 127) below 2e14 and its normalised (value - mean) / std below
// 1e27: finite in float32 (up to 3.4e38), where one by one "positive and finite" (1e38, 1e-45)
// gave NaN. Trained models are far inside (scales near 1e-4 to 1; the trainer floors them at
// kMinScale, train/lmm_train/arith.py MIN_SCALE).
constexpr float kMinScale = 1e-12f, kMaxScale = 1e12f;
constexpr float kMaxOffset = 1e12f;
// Frame rates: a frame time must be printable in a BVH and a plausible capture rate.
constexpr float kMinFps = 1.0f, kMaxFps = 10000.0f;

// Every int8 product is at most kInt8Max^2 in magnitude; a layer's sum of them must fit int32.
static_assert(std::uint64_t(kMaxVectorSize) * kInt8Max * kInt8Max <= std::uint64_t(INT32_MAX),
              "an int8 layer of kMaxVectorSize inputs could overflow its int32 accumulator");

}  // namespace lmm::detail
