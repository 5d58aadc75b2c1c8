#include "core/warp.h"

#include <bit>
#include <cmath>

namespace caustic::warp {

namespace {
constexpr float kPiOver4 = kPi / 4, kPiOver2 = kPi / 2;
// Largest float below 1, so that inverses stay inside [0, 1).
constexpr float kOneMinusEps = 0x1.fffffep-1f;
float unit(float v) { return clamp(v, 0.0f, kOneMinusEps); }
}  // namespace

namespace {

/// cos and sin of x in [-pi/4, pi/4] from their Taylor polynomials to x^10 and x^11. Both
/// series end on a negative term, so the polynomials never exceed the true values (the points
/// stay inside the disc) and fall short by at most (pi/4)^12 / 12! = 1.2e-10, far below a
/// float ulp; the rest is the rounding of the Horner steps. About a third of sincosf's time.
struct CosSin {
  float c, s;
};
inline CosSin cos_sin_quarter(float x) {
  const float x2 = x * x;
  const float c =
      1 + x2 * (-1.0f / 2 + x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320 + x2 * (-1.0f / 3628800)))));
  const float s =
      x * (1 + x2 * (-1.0f / 6 +
                     x2 * (1.0f / 120 + x2 * (-1.0f / 5040 + x2 * (1.0f / 362880 + x2 * (-1.0f / 39916800))))));
  return {c, s};
}

}  // namespace

Vec2 concentric_disc(Vec2 u) {
  const float a = 2 * u.x - 1, b = 2 * u.y - 1;
  if (a == 0 && b == 0) return {0, 0};
  // Right/left wedges (|a| > |b|): r = a, phi = pi/4 * b/a. Top/bottom: r = b,
  // phi = pi/2 - pi/4 * a/b, so cos phi = sin theta, sin phi = cos theta with
  // theta = pi/4 * a/b. Written as selects: which wedge is a coin flip per sample, and a
  // branch on it would be mispredicted half the time.
  const bool side = std::fabs(a) > std::fabs(b);
  const float r = side ? a : b, other = side ? b : a;
  const CosSin cs = cos_sin_quarter(kPiOver4 * (other / r));
  // The swap of cos and sin by bit masks (g++ turns a ternary here back into a branch).
  const uint32_t keep = 0u - static_cast<uint32_t>(side);
  const uint32_t c = std::bit_cast<uint32_t>(cs.c), sn = std::bit_cast<uint32_t>(cs.s);
  return {r * std::bit_cast<float>((c & keep) | (sn & ~keep)), r * std::bit_cast<float>((sn & keep) | (c & ~keep))};
}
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

Vec3 cosine_hemisphere(Vec2 u) {
  Vec2 d = concentric_disc(u);
  float z = safe_sqrt(1 - d.x * d.x - d.y * d.y);
  return {d.x, d.y, z};
}
float cosine_hemisphere_pdf(Vec3 w) { return w.z > 0 ? w.z * kInvPi : 0.0f; }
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

Vec2 uniform_triangle(Vec2 u) {
  // Heitz 2019 ("A low-distortion map between triangle and square"): bijective, no sqrt.
  float b0, b1;
  if (u.y > u.x) {
    b0 = u.x * 0.5f;
    b1 = u.y - b0;
  } else {
    b1 = u.y * 0.5f;
    b0 = u.x - b1;
  }
  return {b0, b1};
}
float uniform_triangle_pdf(Vec2 b) { return (b.x >= 0 && b.y >= 0 && b.x + b.y <= 1) ? 2.0f : 0.0f; }
Vec2 uniform_triangle_inverse(Vec2 b) {
  // Inverse of Heitz's map: the branch is decided by which of b0, b1 is larger.
  if (b.y > b.x) return {unit(2 * b.x), unit(b.y + b.x)};
  return {unit(b.x + b.y), unit(2 * b.y)};
}

}  // namespace caustic::warp
