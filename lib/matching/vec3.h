// The few Vec3 operations the controller, inertialization and characters share, said once.
#pragma once

#include <cmath>

#include "lmm/pose.h"

namespace lmm::detail {

inline Vec3 add(const Vec3& a, const Vec3& b) noexcept { return Vec3{a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) noexcept { return Vec3{a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 scale(const Vec3& a, float s) noexcept { return Vec3{a.x * s, a.y * s, a.z * s}; }
inline float length(const Vec3& a) noexcept { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
inline float distance(const Vec3& a, const Vec3& b) noexcept { return length(sub(a, b)); }

}  // namespace lmm::detail
