#include "core/warp.h"

#include <cmath>

namespace caustic::warp {

namespace {
constexpr float kPiOver4 = kPi / 4, kPiOver2 = kPi / 2;
// Largest float below 1, so that inverses stay inside [0, 1).
constexpr float kOneMinusEps = 0x1.fffffep-1f;
float unit(float v) { return clamp(v, 0.0f, kOneMinusEps); }
}  // namespace

float concentric_disc_pdf(Vec2 p) { return (p.x * p.x + p.y * p.y) <= 1.0f ? kInvPi : 0.0f; }
Vec2 concentric_disc_inverse(Vec2 p) {
  float r = std::sqrt(p.x * p.x + p.y * p.y);
  if (r == 0) return {0.5f, 0.5f};
  float phi = std::atan2(p.y, p.x);  // (-pi, pi]
  // Rotate phi into [-pi/4, 7pi/4) so that each wedge maps to one branch.
  if (phi < -kPiOver4) phi += 2 * kPi;
  float a, b;
  if (phi < kPiOver4) {  // right wedge: a = r, b = a * phi / (pi/4)
    a = r;
    b = phi * a / kPiOver4;
  } else if (phi < 3 * kPiOver4) {  // top wedge: b = r
    b = r;
    a = -(phi - kPiOver2) * b / kPiOver4;
  } else if (phi < 5 * kPiOver4) {  // left wedge: a = -r
    a = -r;
    b = (phi - kPi) * a / kPiOver4;
  } else {  // bottom wedge: b = -r
    b = -r;
    a = -(phi - 3 * kPiOver2) * b / kPiOver4;
  }
  return {unit((a + 1) * 0.5f), unit((b + 1) * 0.5f)};
}

Vec2 cosine_hemisphere_inverse(Vec3 w) { return concentric_disc_inverse({w.x, w.y}); }

Vec3 uniform_hemisphere(Vec2 u) {
  float z = u.x, r = safe_sqrt(1 - z * z), phi = 2 * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}
float uniform_hemisphere_pdf(Vec3 w) { return w.z >= 0 ? 0.5f * kInvPi : 0.0f; }
Vec2 uniform_hemisphere_inverse(Vec3 w) {
  float phi = std::atan2(w.y, w.x);
  if (phi < 0) phi += 2 * kPi;
  return {unit(w.z), unit(phi / (2 * kPi))};
}

Vec3 uniform_sphere(Vec2 u) {
  float z = 1 - 2 * u.x, r = safe_sqrt(1 - z * z), phi = 2 * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}
float uniform_sphere_pdf(Vec3) { return 0.25f * kInvPi; }
Vec2 uniform_sphere_inverse(Vec3 w) {
  float phi = std::atan2(w.y, w.x);
  if (phi < 0) phi += 2 * kPi;
  return {unit((1 - w.z) * 0.5f), unit(phi / (2 * kPi))};
}

Vec3 uniform_cone(Vec2 u, float cos_max) {
  float z = 1 - u.x * (1 - cos_max), r = safe_sqrt(1 - z * z), phi = 2 * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}
float uniform_cone_pdf(Vec3 w, float cos_max) {
  if (cos_max >= 1) return 0.0f;  // a cone of zero angle has no density (a delta)
  return w.z >= cos_max ? 1.0f / (2 * kPi * (1 - cos_max)) : 0.0f;
}
Vec2 uniform_cone_inverse(Vec3 w, float cos_max) {
  float phi = std::atan2(w.y, w.x);
  if (phi < 0) phi += 2 * kPi;
  float denom = 1 - cos_max;
  return {unit(denom > 0 ? (1 - w.z) / denom : 0.0f), unit(phi / (2 * kPi))};
}

float uniform_triangle_pdf(Vec2 b) {
  return (b.x >= 0 && b.y >= 0 && b.x + b.y <= 1) ? 2.0f : 0.0f;
}
Vec2 uniform_triangle_inverse(Vec2 b) {
  // Inverse of Heitz's map: the branch is decided by which of b0, b1 is larger.
  if (b.y > b.x) return {unit(2 * b.x), unit(b.y + b.x)};
  return {unit(b.x + b.y), unit(2 * b.y)};
}

}  // namespace caustic::warp
