// Warps from the unit square to common domains. Each comes as sample / pdf / inverse:
// sample maps u in [0,1)^2 to the domain, pdf is the density of that map with respect to the
// domain's measure (solid angle or area), inverse maps a point back to the square.
#pragma once

#include "core/math.h"

namespace caustic::warp {

// Cosine-weighted hemisphere around +z (Malley's method over the concentric disc).
Vec3 cosine_hemisphere(Vec2 u);
float cosine_hemisphere_pdf(Vec3 w);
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
Vec2 concentric_disc(Vec2 u);
float concentric_disc_pdf(Vec2 p);
Vec2 concentric_disc_inverse(Vec2 p);

// Uniform barycentrics (b0, b1) on a triangle (b2 = 1 - b0 - b1); pdf is 1 / area in
// barycentric space, i.e. 2 (multiply by 1 / (2 * area) for world area).
Vec2 uniform_triangle(Vec2 u);
float uniform_triangle_pdf(Vec2 b);
Vec2 uniform_triangle_inverse(Vec2 b);

}  // namespace caustic::warp
