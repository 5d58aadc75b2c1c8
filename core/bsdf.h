// BSDFs in the local shading frame (normal = +z). Directions point away from the surface.
//
// eval() returns f(wo, wi) * |cos(theta_i)|, pdf() the solid-angle density that sample()
// uses, and sample() a direction with weight = eval / pdf (for delta components, the
// weight of the chosen ideal direction). Delta components are never returned by eval/pdf.
//
// Sidedness: Lambertian, Glossy and Mirror are two-sided: the caller flips the frame so that
// wo.z >= 0 (up to shading-normal deviation). Dielectric is not flipped: wo.z > 0 means wo
// is on the outside (the side the geometric normal points to).
#pragma once

#include <optional>

#include "core/material.h"
#include "core/math.h"
#include "core/sampler.h"
#include "core/warp.h"

namespace caustic {

/// Radiance: the quantity carried from lights to the eye (path tracing). Importance: the
/// adjoint (light tracing, photons); refraction's 1/eta^2 radiance scaling is omitted.
enum class Transport : uint8_t { Radiance, Importance };

struct BsdfSample {
  Vec3 wi;
  Color weight;   // f * |cos theta_i| / pdf
  float pdf = 0;  // solid-angle density; for delta components the discrete probability
  bool delta = false;
  bool transmission = false;
  /// eta_t / eta_i of a refraction (a radiance weight then carries 1 / eta^2), else 1.
  float eta = 1;
};

/// A material resolved at one surface point (texture applied).
struct Bsdf {
  MaterialKind kind = MaterialKind::Lambertian;
  Color color{0.8f, 0.8f, 0.8f};
  float metallic = 0;
  float alpha = 1;  // GGX roughness alpha = roughness^2 (clamped away from 0)
  float ior = 1.5f;

  static Bsdf from_material(const Material& m, Color texture = Color(1.0f));

  bool is_delta() const { return kind == MaterialKind::Mirror || kind == MaterialKind::Dielectric; }
  bool has_transmission() const { return kind == MaterialKind::Dielectric; }

  // The Lambertian cases are inline (the most common vertex, where a call's result read back
  // from memory costs more than the arithmetic); the other models are in bsdf.cpp.
  Color eval(Vec3 wo, Vec3 wi) const {
    if (kind != MaterialKind::Lambertian) return eval_other(wo, wi);
    const float c = upper_cos(wo, wi);
    return c > 0 ? color * (kInvPi * c) : Color(0.0f);
  }
  float pdf(Vec3 wo, Vec3 wi) const {
    if (kind != MaterialKind::Lambertian) return pdf_other(wo, wi);
    return warp::cosine_hemisphere_pdf({0, 0, upper_cos(wo, wi)});
  }
  /// u_lobe picks a component, u the direction. nullopt when no direction can be sampled.
  std::optional<BsdfSample> sample(Vec3 wo, float u_lobe, Vec2 u,
                                   Transport mode = Transport::Radiance) const {
    if (kind != MaterialKind::Lambertian) return sample_other(wo, u_lobe, u, mode);
    const Vec3 wi = warp::cosine_hemisphere(u);
    const float pdf = warp::cosine_hemisphere_pdf(wi);
    if (!(pdf > 0)) return std::nullopt;
    return BsdfSample{wo.z < 0 ? Vec3(wi.x, wi.y, -wi.z) : wi, color, pdf, false, false};
  }
  /// Which of sample()'s numbers this BSDF reads: the component choice (glossy: diffuse or
  /// specular lobe; dielectric: reflect or refract) and the direction (Lambertian, glossy).
  /// A mirror reads neither.
  bool uses_lobe_choice() const {
    return kind == MaterialKind::Glossy || kind == MaterialKind::Dielectric;
  }
  bool uses_direction() const {
    return kind == MaterialKind::Lambertian || kind == MaterialKind::Glossy;
  }
  /// sample() with its numbers drawn from the BSDF dimensions of bounce `dim` (dims::kBsdfLobe,
  /// dims::kBsdfDir): only those this BSDF reads are drawn, which leaves every value as it
  /// would be if all were (the sampler's dimensions are positional) and saves the others.
  std::optional<BsdfSample> sample(Vec3 wo, Sampler& sampler, uint32_t dim,
                                   Transport mode = Transport::Radiance) const {
    float u_lobe = 0.5f;
    Vec2 u{0.5f, 0.5f};
    if (uses_lobe_choice()) {
      sampler.seek(dim + dims::kBsdfLobe);
      u_lobe = sampler.next_1d();
    }
    if (uses_direction()) {
      sampler.seek(dim + dims::kBsdfDir);
      u = sampler.next_2d();
    }
    return sample(wo, u_lobe, u, mode);
  }
  /// Rough reflectance at wo, used for Russian roulette and photon survival (in [0, 1]).
  Color albedo_hint(Vec3 wo) const;

 private:
  /// wi.z with the pair mirrored to wo.z >= 0 (two-sided models): positive when wi is on
  /// wo's side.
  static float upper_cos(Vec3 wo, Vec3 wi) { return wo.z < 0 ? -wi.z : wi.z; }
  Color eval_other(Vec3 wo, Vec3 wi) const;
  float pdf_other(Vec3 wo, Vec3 wi) const;
  std::optional<BsdfSample> sample_other(Vec3 wo, float u_lobe, Vec2 u, Transport mode) const;
};

/// Directional albedo E(cos_o) of the Glossy BSDF's dielectric specular lobe (Schlick Fresnel
/// with F0 = 0.04 times GGX D and height-correlated Smith V, integrated over the hemisphere)
/// at GGX alpha, from the table the Glossy BSDF uses; and its cosine-weighted average
/// E_avg = 2 int_0^1 E(mu) mu dmu. See docs/bsdfs.md.
float glossy_specular_albedo(float cos_o, float alpha);
float glossy_specular_albedo_average(float alpha);

/// Unpolarised Fresnel reflectance of a smooth dielectric interface; cos_i is the cosine on
/// the incident side (may be negative: then the ray arrives from inside, eta is inverted).
/// Under total internal reflection: reflectance 1, cos_t 0. cos_t is the transmitted
/// cosine's magnitude.
struct Fresnel {
  float reflectance;
  float cos_t;
};
Fresnel fresnel_dielectric(float cos_i, float eta);

/// The adjoint BSDF's shading-normal correction for importance transport (Veach 1997,
/// section 5.3): |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|); 0 where it is undefined. Photons and
/// light paths multiply their BSDF weights by it.
inline float shading_correction(Vec3 wo, Vec3 wi, Vec3 ng, Vec3 ns) {
  float num = std::fabs(dot(wo, ns)) * std::fabs(dot(wi, ng));
  float den = std::fabs(dot(wo, ng)) * std::fabs(dot(wi, ns));
  return den > 0 ? num / den : 0.0f;
}

/// A direction pair is geometrically consistent when reflection stays on one side of the
/// true surface (normal ng) and transmission crosses it (shading normals can claim
/// otherwise). The side is wo's, whichever way ng points: glass is shaded without turning
/// ng, so a reflection inside it has both cosines negative.
inline bool geometric_ok(Vec3 wo, Vec3 wi, Vec3 ng, bool transmission) {
  float a = dot(wo, ng), b = dot(wi, ng);
  return transmission ? a * b < 0 : a * b > 0;
}

}  // namespace caustic
