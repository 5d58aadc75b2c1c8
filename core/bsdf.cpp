// The four BSDF models of core/bsdf.h: Lambertian, ideal mirror, smooth dielectric and the
// glTF 2.0 metallic-roughness BRDF (GGX, height-correlated Smith, Schlick Fresnel).
#include "core/bsdf.h"

#include <cmath>

#include "core/warp.h"

namespace caustic {

namespace {

constexpr float kMinAlpha = 1e-3f;      // smoothest GGX lobe; below it use Mirror instead
constexpr float kDielectricF0 = 0.04f;  // glTF: reflectance at normal incidence for ior 1.5
constexpr float kMinLobeProb = 0.05f;   // a lobe with non-zero value is never starved

float pow5(float x) {
  float x2 = x * x;
  return x2 * x2 * x;
}
Color saturate(Color c) { return vmin(vmax(c, Color(0.0f)), Color(1.0f)); }

/// Schlick's weight (1 - cos)^5, the part of the reflectance that grows towards grazing.
float schlick_weight(float cos) { return pow5(1 - clamp(cos, 0.0f, 1.0f)); }
float schlick(float f0, float cos) { return f0 + (1 - f0) * schlick_weight(cos); }
Color schlick(Color f0, float cos) { return f0 + (Color(1.0f) - f0) * schlick_weight(cos); }

// ---- Two-sided reflection ------------------------------------------------------------------

/// A (wo, wi) pair mirrored through the surface so that wo.z >= 0; reflection needs wi.z > 0.
struct UpperPair {
  Vec3 wo, wi;
  bool reflects() const { return wi.z > 0; }
};
UpperPair to_upper(Vec3 wo, Vec3 wi) {
  if (wo.z < 0) {
    wo.z = -wo.z;
    wi.z = -wi.z;
  }
  return {wo, wi};
}
Vec3 upper(Vec3 wo) { return {wo.x, wo.y, std::fabs(wo.z)}; }
/// Maps a direction sampled for upper(wo) back to wo's side.
Vec3 to_side_of(Vec3 w, Vec3 wo) { return wo.z < 0 ? Vec3(w.x, w.y, -w.z) : w; }

// ---- GGX (Trowbridge-Reitz), isotropic -----------------------------------------------------

/// D(h) for a unit h with h.z >= 0; the denominator cos^2 (a^2 - 1) + 1 is written as
/// sin^2 + a^2 cos^2 so that it keeps its precision at small alpha.
float ggx_d(Vec3 h, float a2) {
  float t = (h.x * h.x + h.y * h.y) + a2 * h.z * h.z;
  return a2 / (kPi * t * t);
}

/// Height-correlated Smith visibility V = G2 / (4 cos_o cos_i), times cos_i (cos_i > 0).
/// Finite at cos_o = 0: the limit is 0.5 / alpha.
float visibility_cos(float cos_o, float cos_i, float a2) {
  float lo = cos_i * std::sqrt(cos_o * cos_o * (1 - a2) + a2);
  float li = cos_o * std::sqrt(cos_i * cos_i * (1 - a2) + a2);
  return 0.5f * cos_i / (lo + li);
}

/// Solid-angle density of wi = reflect(wo, h) when h is drawn from the visible normals of wo:
/// D_wo(h) / (4 wo.h) = G1(wo) D(h) / (4 cos_o), with G1(wo) / cos_o written so that it stays
/// finite at cos_o = 0.
float vndf_reflection_pdf(float cos_o, Vec3 h, float a2) {
  float two_cos_over_g1 = cos_o + std::sqrt(a2 + (1 - a2) * cos_o * cos_o);
  return ggx_d(h, a2) / (2 * two_cos_over_g1);
}

/// Visible-normal sampling by spherical caps (Dupuy & Benyoub 2023): in the configuration
/// stretched to alpha = 1, visible normals are v + (a point uniform on the sphere's cap
/// z > -v.z). Returns a zero vector in the measure-zero case where no normal is defined.
Vec3 sample_vndf(Vec3 wo, float alpha, Vec2 u) {
  Vec3 v = normalize(Vec3(alpha * wo.x, alpha * wo.y, wo.z));
  float phi = 2 * kPi * u.x;
  float z = (1 - u.y) * (1 + v.z) - v.z;
  float r = safe_sqrt(1 - z * z);
  Vec3 hs = Vec3(r * std::cos(phi), r * std::sin(phi), z) + v;
  Vec3 h(alpha * hs.x, alpha * hs.y, std::max(hs.z, 0.0f));
  float len = length(h);
  return len > 0 ? h / len : Vec3(0.0f);
}

/// normalize(wo + wi) for wo.z >= 0, wi.z > 0, rescaled first so that the sum of two nearly
/// opposite grazing directions does not underflow.
Vec3 half_vector(Vec3 wo, Vec3 wi) {
  Vec3 h = wo + wi;
  float m = max_component(vabs(h));
  if (!(m > 0)) return {0, 0, 1};
  return normalize(h / m);
}

// ---- Glossy: glTF metallic-roughness -------------------------------------------------------

/// Probability of sampling the specular lobe: the lobes' reflectances estimated at wo with
/// the Fresnel term at the mirror configuration (v.h = cos_o).
float specular_probability(const Bsdf& b, float cos_o) {
  float f_dielectric = schlick(kDielectricF0, cos_o);
  float diffuse = (1 - b.metallic) * average(b.color) * (1 - f_dielectric);
  if (!(diffuse > 0)) return 1;
  float specular = (1 - b.metallic) * f_dielectric + b.metallic * average(schlick(b.color, cos_o));
  return clamp(specular / (specular + diffuse), kMinLobeProb, 1 - kMinLobeProb);
}

/// f * cos_i for wo.z >= 0, wi.z > 0.
Color glossy_eval(const Bsdf& b, Vec3 wo, Vec3 wi) {
  float a2 = b.alpha * b.alpha;
  Vec3 h = half_vector(wo, wi);
  float fresnel_weight = schlick_weight(dot(wo, h));
  float specular = ggx_d(h, a2) * visibility_cos(wo.z, wi.z, a2);  // D V cos_i
  float f_dielectric = kDielectricF0 + (1 - kDielectricF0) * fresnel_weight;
  Color diffuse = b.color * (kInvPi * wi.z);
  Color dielectric = diffuse * (1 - f_dielectric) + Color(specular * f_dielectric);
  Color metal = (b.color + (Color(1.0f) - b.color) * fresnel_weight) * specular;
  return lerp(dielectric, metal, b.metallic);
}

/// Mixture density of the specular (visible normals) and diffuse (cosine) strategies.
float glossy_pdf(const Bsdf& b, Vec3 wo, Vec3 wi) {
  float a2 = b.alpha * b.alpha;
  float p_specular = specular_probability(b, wo.z);
  float specular = vndf_reflection_pdf(wo.z, half_vector(wo, wi), a2);
  return p_specular * specular + (1 - p_specular) * warp::cosine_hemisphere_pdf(wi);
}

/// A direction for wo.z >= 0, before it is checked to lie above the surface.
Vec3 glossy_direction(const Bsdf& b, Vec3 wo, float u_lobe, Vec2 u) {
  if (u_lobe < specular_probability(b, wo.z)) {
    Vec3 h = sample_vndf(wo, b.alpha, u);
    return reflect(wo, h);
  }
  return warp::cosine_hemisphere(u);
}

// ---- Smooth dielectric ---------------------------------------------------------------------

/// Refraction of wo through the interface (eta = eta_t / eta_i), given the transmitted cosine.
Vec3 refract_local(Vec3 wo, float eta, float cos_t) {
  float z = wo.z > 0 ? -cos_t : cos_t;
  return normalize(Vec3(-wo.x / eta, -wo.y / eta, z));
}

std::optional<BsdfSample> sample_dielectric(const Bsdf& b, Vec3 wo, float u_lobe, Transport mode) {
  Fresnel fr = fresnel_dielectric(wo.z, b.ior);
  if (u_lobe < fr.reflectance) {
    return BsdfSample{Vec3(-wo.x, -wo.y, wo.z), Color(1.0f), fr.reflectance, true, false};
  }
  float eta = wo.z > 0 ? b.ior : 1 / b.ior;
  Color weight = mode == Transport::Radiance ? b.color / (eta * eta) : b.color;
  return BsdfSample{refract_local(wo, eta, fr.cos_t), weight, 1 - fr.reflectance, true, true};
}

// ---- Reflection models with a density -----------------------------------------------------

std::optional<BsdfSample> sample_lambertian(const Bsdf& b, Vec3 wo, Vec2 u) {
  Vec3 wi = warp::cosine_hemisphere(u);
  float pdf = warp::cosine_hemisphere_pdf(wi);
  if (!(pdf > 0)) return std::nullopt;
  return BsdfSample{to_side_of(wi, wo), b.color, pdf, false, false};
}

std::optional<BsdfSample> sample_glossy(const Bsdf& b, Vec3 wo, float u_lobe, Vec2 u) {
  Vec3 wo_up = upper(wo);
  Vec3 wi = glossy_direction(b, wo_up, u_lobe, u);
  if (!(wi.z > 0)) return std::nullopt;
  float pdf = glossy_pdf(b, wo_up, wi);
  Color value = glossy_eval(b, wo_up, wi);
  if (!(pdf > 0) || !is_finite(value)) return std::nullopt;
  return BsdfSample{to_side_of(wi, wo), value / pdf, pdf, false, false};
}

}  // namespace

Bsdf Bsdf::from_material(const Material& m, Color texture) {
  Bsdf b;
  b.kind = m.kind;
  b.color = vmax(m.base_color * texture, Color(0.0f));
  b.metallic = clamp(m.metallic, 0.0f, 1.0f);
  b.alpha = std::max(sqr(clamp(m.roughness, 0.0f, 1.0f)), kMinAlpha);
  b.ior = m.ior > 0 ? m.ior : 1.5f;
  return b;
}

Color Bsdf::eval(Vec3 wo, Vec3 wi) const {
  UpperPair p = to_upper(wo, wi);
  if (!p.reflects()) return Color(0.0f);
  switch (kind) {
    case MaterialKind::Lambertian:
      return color * (kInvPi * p.wi.z);
    case MaterialKind::Glossy:
      return glossy_eval(*this, p.wo, p.wi);
    case MaterialKind::Mirror:
    case MaterialKind::Dielectric:
      break;
  }
  return Color(0.0f);
}

float Bsdf::pdf(Vec3 wo, Vec3 wi) const {
  UpperPair p = to_upper(wo, wi);
  if (!p.reflects()) return 0;
  switch (kind) {
    case MaterialKind::Lambertian:
      return warp::cosine_hemisphere_pdf(p.wi);
    case MaterialKind::Glossy:
      return glossy_pdf(*this, p.wo, p.wi);
    case MaterialKind::Mirror:
    case MaterialKind::Dielectric:
      break;
  }
  return 0;
}

std::optional<BsdfSample> Bsdf::sample(Vec3 wo, float u_lobe, Vec2 u, Transport mode) const {
  switch (kind) {
    case MaterialKind::Lambertian:
      return sample_lambertian(*this, wo, u);
    case MaterialKind::Glossy:
      return sample_glossy(*this, wo, u_lobe, u);
    case MaterialKind::Mirror:
      return BsdfSample{Vec3(-wo.x, -wo.y, wo.z), color, 1.0f, true, false};
    case MaterialKind::Dielectric:
      return sample_dielectric(*this, wo, u_lobe, mode);
  }
  return std::nullopt;
}

Color Bsdf::albedo_hint(Vec3 wo) const {
  float cos_o = std::fabs(wo.z);
  switch (kind) {
    case MaterialKind::Lambertian:
    case MaterialKind::Mirror:
      return saturate(color);
    case MaterialKind::Dielectric: {
      float f = fresnel_dielectric(wo.z, ior).reflectance;
      return saturate(Color(f) + color * (1 - f));
    }
    case MaterialKind::Glossy: {
      float f = schlick(kDielectricF0, cos_o);
      Color dielectric = Color(f) + color * (1 - f);
      return saturate(lerp(dielectric, schlick(color, cos_o), metallic));
    }
  }
  return Color(0.0f);
}

Fresnel fresnel_dielectric(float cos_i, float eta) {
  cos_i = clamp(cos_i, -1.0f, 1.0f);
  if (cos_i < 0) {
    cos_i = -cos_i;
    eta = 1 / eta;
  }
  float sin2_t = (1 - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1) return {1.0f, 0.0f};
  float cos_t = safe_sqrt(1 - sin2_t);
  float r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  float r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  return {0.5f * (r_s * r_s + r_p * r_p), cos_t};
}

}  // namespace caustic
