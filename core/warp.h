// Warps from the unit square to common domains. Each comes as sample / pdf / inverse:
// sample maps u in [0,1)^2 to the domain, pdf is the density of that map with respect to the
// domain's measure (solid angle or area), inverse maps a point back to the square.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

#include "core/math.h"

namespace caustic::warp {

// Cosine-weighted hemisphere around +z (Malley's method over the concentric disc).
inline Vec3 cosine_hemisphere(Vec2 u);       // defined below
inline float cosine_hemisphere_pdf(Vec3 w);  // defined below
Vec2 cosine_hemisphere_inverse(Vec3 w);

// Uniform hemisphere around +z.
Vec3 uniform_hemisphere(Vec2 u);
float uniform_hemisphere_pdf(Vec3 w);
Vec2 uniform_hemisphere_inverse(Vec3 w);

// Uniform sphere.
Vec3 uniform_sphere(Vec2 u);
float uniform_sphere_pdf(Vec3 w);
Vec2 uniform_sphere_inverse(Vec3 w);

// Uniform cone around +z with half-angle acos(cos_max).
Vec3 uniform_cone(Vec2 u, float cos_max);
float uniform_cone_pdf(Vec3 w, float cos_max);
Vec2 uniform_cone_inverse(Vec3 w, float cos_max);

// Concentric (Shirley-Chiu) map onto the unit disc; pdf is with respect to area.
inline Vec2 concentric_disc(Vec2 u);  // defined below
float concentric_disc_pdf(Vec2 p);
Vec2 concentric_disc_inverse(Vec2 p);

// Uniform barycentrics (b0, b1) on a triangle (b2 = 1 - b0 - b1); pdf is 1 / area in
// barycentric space, i.e. 2 (multiply by 1 / (2 * area) for world area).
inline Vec2 uniform_triangle(Vec2 u);  // defined below
float uniform_triangle_pdf(Vec2 b);
Vec2 uniform_triangle_inverse(Vec2 b);

// ---- inline definitions (on every path vertex) ---------------------------------------

/// cos and sin of x in [-pi/4, pi/4] from their Taylor polynomials to x^10 and x^11. Both
/// series end on a negative term, so the polynomials never exceed the true values (the points
/// stay inside the disc) and fall short by at most (pi/4)^12 / 12! = 1.2e-10, far below a
/// float ulp; the rest is the rounding of the Horner steps. About a third of sincosf's time.
template <typename T>
struct CosSin {
  T c, s;
};
/// (A template so that the four-lane code of the path tracer, passes/path_lanes.cpp, computes
/// the same values as concentric_disc.)
template <typename T>
inline CosSin<T> cos_sin_quarter(T x) {
  const T x2 = x * x;
  const T c =
      1.0f +
      x2 * (-1.0f / 2 +
            x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320 + x2 * (-1.0f / 3628800)))));
  const T s =
      x * (1.0f + x2 * (-1.0f / 6 +
                        x2 * (1.0f / 120 + x2 * (-1.0f / 5040 +
                                                 x2 * (1.0f / 362880 + x2 * (-1.0f / 39916800))))));
  return {c, s};
}

inline Vec2 concentric_disc(Vec2 u) {
  const float a = 2 * u.x - 1, b = 2 * u.y - 1;
  if (a == 0 && b == 0) return {0, 0};
  // Right/left wedges (|a| > |b|): r = a, phi = pi/4 * b/a. Top/bottom: r = b,
  // phi = pi/2 - pi/4 * a/b, so cos phi = sin theta, sin phi = cos theta with
  // theta = pi/4 * a/b. Written as selects: which wedge is a coin flip per sample, and a
  // branch on it would be mispredicted half the time.
  const bool side = std::fabs(a) > std::fabs(b);
  const float r = side ? a : b, other = side ? b : a;
  const CosSin<float> cs = cos_sin_quarter((kPi / 4) * (other / r));
  // The swap of cos and sin by bit masks (g++ turns a ternary here back into a branch).
  const uint32_t keep = 0u - static_cast<uint32_t>(side);
  const uint32_t c = std::bit_cast<uint32_t>(cs.c), sn = std::bit_cast<uint32_t>(cs.s);
  return {r * std::bit_cast<float>((c & keep) | (sn & ~keep)),
          r * std::bit_cast<float>((sn & keep) | (c & ~keep))};
}

inline Vec3 cosine_hemisphere(Vec2 u) {
  Vec2 d = concentric_disc(u);
  float z = safe_sqrt(1 - d.x * d.x - d.y * d.y);
  return {d.x, d.y, z};
}
inline float cosine_hemisphere_pdf(Vec3 w) { return w.z > 0 ? w.z * kInvPi : 0.0f; }

inline Vec2 uniform_triangle(Vec2 u) {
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

}  // namespace caustic::warp
