// The rotation arithmetic of lmm/quat.h. Heap-free: compiled into the full library and into the
// micro runtime. The conversions mirror train/lmm_train/quat.py; the golden-vector tests pin the
// two together.
#include "lmm/quat.h"

#include <cmath>

namespace lmm {

Quat quat_mul(const Quat& a, const Quat& b) noexcept {
  return Quat{a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Vec3 quat_rotate(const Quat& q, const Vec3& v) noexcept {
  // v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
  const Vec3 t{2.0f * (q.y * v.z - q.z * v.y), 2.0f * (q.z * v.x - q.x * v.z), 2.0f * (q.x * v.y - q.y * v.x)};
  return Vec3{v.x + q.w * t.x + (q.y * t.z - q.z * t.y), v.y + q.w * t.y + (q.z * t.x - q.x * t.z),
              v.z + q.w * t.z + (q.x * t.y - q.y * t.x)};
}

Quat quat_conjugate(const Quat& q) noexcept { return Quat{q.w, -q.x, -q.y, -q.z}; }

Quat quat_normalised(const Quat& q) noexcept {
  const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 0.0f)) return Quat{};
  return Quat{q.w / n, q.x / n, q.y / n, q.z / n};
}

Quat quat_abs(const Quat& q) noexcept { return q.w < 0.0f ? Quat{-q.w, -q.x, -q.y, -q.z} : q; }

Quat quat_from_rotation_vector(const Vec3& v) noexcept {
  // In double: small angles lose nothing to sin(a/2)/a's cancellation.
  const double angle = std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
  if (angle < 1e-9) return quat_normalised(Quat{1.0f, v.x * 0.5f, v.y * 0.5f, v.z * 0.5f});
  const double s = std::sin(angle * 0.5) / angle;
  return Quat{float(std::cos(angle * 0.5)), float(v.x * s), float(v.y * s), float(v.z * s)};
}

Vec3 quat_to_rotation_vector(const Quat& q) noexcept {
  const Quat a = quat_abs(q);
  const double s = std::sqrt(double(a.x) * a.x + double(a.y) * a.y + double(a.z) * a.z);
  if (s < 1e-9) return Vec3{2.0f * a.x, 2.0f * a.y, 2.0f * a.z};
  const double k = 2.0 * std::atan2(s, double(a.w)) / s;
  return Vec3{float(a.x * k), float(a.y * k), float(a.z * k)};
}

void integrate_root(Vec3& position, Quat& rotation, const Vec3& velocity, const Vec3& angular_velocity,
                    float dt) noexcept {
  const Vec3 v = quat_rotate(rotation, velocity);
  const Vec3 w = quat_rotate(rotation, angular_velocity);
  position = Vec3{position.x + v.x * dt, position.y + v.y * dt, position.z + v.z * dt};
  rotation = quat_normalised(quat_mul(quat_from_rotation_vector(Vec3{w.x * dt, w.y * dt, w.z * dt}), rotation));
}

namespace {

Vec3 cross(const Vec3& a, const Vec3& b) noexcept {
  return Vec3{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

Vec3 normalised(const Vec3& v) noexcept {
  const float n = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  if (!(n > 0.0f)) return Vec3{0, 0, 0};
  return Vec3{v.x / n, v.y / n, v.z / n};
}

// Rotation matrix (columns c0 c1 c2) to quaternion, branching on the largest diagonal term.
Quat quat_from_columns(const Vec3& c0, const Vec3& c1, const Vec3& c2) noexcept {
  const float m00 = c0.x, m10 = c0.y, m20 = c0.z;
  const float m01 = c1.x, m11 = c1.y, m21 = c1.z;
  const float m02 = c2.x, m12 = c2.y, m22 = c2.z;
  Quat q;
  if (m22 < 0.0f) {
    if (m00 > m11) {
      q = Quat{m21 - m12, 1.0f + m00 - m11 - m22, m10 + m01, m02 + m20};
    } else {
      q = Quat{m02 - m20, m10 + m01, 1.0f - m00 + m11 - m22, m21 + m12};
    }
  } else {
    if (m00 < -m11) {
      q = Quat{m10 - m01, m02 + m20, m21 + m12, 1.0f - m00 - m11 + m22};
    } else {
      q = Quat{1.0f + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01};
    }
  }
  return quat_normalised(q);
}

}  // namespace

Quat quat_from_xform_xy(const float* m) noexcept {
  const Vec3 x{m[0], m[2], m[4]};
  const Vec3 y{m[1], m[3], m[5]};
  const Vec3 c2 = normalised(cross(x, y));
  const Vec3 c1 = normalised(cross(c2, x));
  const Vec3 c0 = normalised(x);
  return quat_from_columns(c0, c1, c2);
}

void compose_transform(const Quat& parent_rotation, const Vec3& parent_position, const Quat& local_rotation,
                       const Vec3& local_position, Quat* rotation, Vec3* position) noexcept {
  const Vec3 offset = quat_rotate(parent_rotation, local_position);
  *position = Vec3{parent_position.x + offset.x, parent_position.y + offset.y, parent_position.z + offset.z};
  *rotation = quat_mul(parent_rotation, local_rotation);
}

}  // namespace lmm
