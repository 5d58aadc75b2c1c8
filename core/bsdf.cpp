// The four BSDF models of core/bsdf.h: Lambertian, ideal mirror, smooth dielectric and the
// glTF 2.0 metallic-roughness BRDF (GGX, height-correlated Smith, Schlick Fresnel), whose
// dielectric base is coupled to its specular layer by albedo scaling (see docs/bsdfs.md).
#include "core/bsdf.h"

#include <array>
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

/// Solid-angle density of wi = reflect(wo, h) when h is drawn from the visible normals of wo,
/// given d = D(h): D_wo(h) / (4 wo.h) = G1(wo) D(h) / (4 cos_o), with G1(wo) / cos_o written
/// so that it stays finite at cos_o = 0.
float vndf_reflection_pdf_from_d(float cos_o, float d, float a2) {
  float two_cos_over_g1 = cos_o + std::sqrt(a2 + (1 - a2) * cos_o * cos_o);
  return d / (2 * two_cos_over_g1);
}

/// Visible-normal sampling by spherical caps (Dupuy & Benyoub 2023): in the configuration
/// stretched to alpha = 1, visible normals are v + (a point uniform on the sphere's cap
/// z > -v.z). sample() takes the cap point's azimuth as its cosine and sine and u2 for its
/// height; it returns a zero vector in the measure-zero case where no normal is defined.
struct VisibleNormals {
  Vec3 v;  // wo stretched to alpha = 1
  float alpha;
  VisibleNormals(Vec3 wo, float a) : v(normalize(Vec3(a * wo.x, a * wo.y, wo.z))), alpha(a) {}
  /// The normal before normalisation (length 0 where none is defined).
  Vec3 sample_unnormalised(float cos_phi, float sin_phi, float u2) const {
    float z = (1 - u2) * (1 + v.z) - v.z;
    float r = safe_sqrt(1 - z * z);
    Vec3 hs = Vec3(r * cos_phi, r * sin_phi, z) + v;
    return {alpha * hs.x, alpha * hs.y, std::max(hs.z, 0.0f)};
  }
  Vec3 sample(float cos_phi, float sin_phi, float u2) const {
    Vec3 h = sample_unnormalised(cos_phi, sin_phi, u2);
    float len = length(h);
    return len > 0 ? h / len : Vec3(0.0f);
  }
};
Vec3 sample_vndf(Vec3 wo, float alpha, Vec2 u) {
  float phi = 2 * kPi * u.x;
  return VisibleNormals(wo, alpha).sample(std::cos(phi), std::sin(phi), u.y);
}

/// normalize(wo + wi) for wo.z >= 0, wi.z > 0, rescaled first so that the sum of two nearly
/// opposite grazing directions does not underflow.
Vec3 half_vector(Vec3 wo, Vec3 wi) {
  Vec3 h = wo + wi;
  float m = max_component(vabs(h));
  if (!(m > 0)) return {0, 0, 1};
  return normalize(h / m);
}

// ---- Directional albedo of the dielectric specular lobe -------------------------------------
//
// E(mu, alpha) = integral over the hemisphere of F(v.h) D V cos_i, F = Schlick with F0 = 0.04:
// what the Glossy BSDF's dielectric specular lobe reflects from a direction with cosine mu, and
// E_avg(alpha) = 2 int_0^1 E(mu) mu dmu. Tabulated once, on first use, at 32 cosines x 24 alphas
// and interpolated bicubically (Catmull-Rom); E_avg is integrated from the interpolated rows.
// docs/bsdfs.md gives the measured accuracy.

constexpr int kAlbedoMu = 32, kAlbedoAlpha = 24;
/// The quadrature rule: a Fibonacci lattice (size and generator consecutive Fibonacci numbers)
/// mapped through the lobe's own visible-normal sampling, the azimuth restricted to half a
/// turn since the lobe is symmetric about the plane of incidence.
constexpr int kLatticeSize = 377, kLatticeStep = 233;

/// Row j of the table belongs to alpha_j, log-spaced from kMinAlpha to 1.
float albedo_row_alpha(int j) {
  return kMinAlpha * std::pow(1 / kMinAlpha, float(j) / (kAlbedoAlpha - 1));
}
/// alpha in [kMinAlpha, 1] -> fractional row index in [0, kAlbedoAlpha - 1].
float albedo_row_coordinate(float alpha) {
  const float scale = (kAlbedoAlpha - 1) / std::log(1 / kMinAlpha);
  return clamp(std::log(alpha / kMinAlpha) * scale, 0.0f, float(kAlbedoAlpha - 1));
}

/// The cosine axis at alpha, mu in [0, 1] -> [0, 1]: a blend of Schlick's 1 - (1 - mu)^4, which
/// resolves the Fresnel curvature at moderate cosines, a uniform part, and a rational part graded
/// on the scale 2 alpha, which resolves the shadowing feature near grazing.
float albedo_axis(float mu, float alpha) {
  float s = 2 * alpha, t = sqr(sqr(1 - mu));
  return 0.4f * (1 - t) + 0.2f * mu + 0.4f * mu * (1 + s) / (mu + s);
}
/// The cosine at axis position x (bisection; only used to build the table).
float albedo_axis_inverse(float x, float alpha) {
  float lo = 0, hi = 1;
  for (int i = 0; i < 32; ++i) {
    float mid = 0.5f * (lo + hi);
    (albedo_axis(mid, alpha) < x ? lo : hi) = mid;
  }
  return 0.5f * (lo + hi);
}

/// The cosine at node i of the row at alpha, the axis position i / (kAlbedoMu - 1).
float albedo_node(int i, float alpha) {
  if (i <= 0) return 0;
  if (i >= kAlbedoMu - 1) return 1;
  return albedo_axis_inverse(float(i) / (kAlbedoMu - 1), alpha);
}

/// Catmull-Rom weights of p0..p3 for the spline between p1 and p2 at t in [0, 1].
std::array<float, 4> catmull_rom_weights(float t) {
  float t2 = t * t, t3 = t2 * t;
  return {0.5f * (-t3 + 2 * t2 - t), 0.5f * (3 * t3 - 5 * t2 + 2), 0.5f * (-3 * t3 + 4 * t2 + t),
          0.5f * (t3 - t2)};
}

/// G2 / G1(wo) for cos_o >= 0, cos_i > 0: D V cos_i over the visible-normal density of wi, the
/// weight of a visible-normal sample of the specular lobe before Fresnel. lambda_o is
/// sqrt(a2 + (1 - a2) cos_o^2), the shared factor of visibility_cos and vndf_reflection_pdf_from_d.
float vndf_weight(float cos_o, float lambda_o, float cos_i, float a2) {
  float lambda_i = std::sqrt(a2 + (1 - a2) * cos_i * cos_i);
  return cos_i * (cos_o + lambda_o) / (cos_i * lambda_o + cos_o * lambda_i);
}

/// E on the grid of axis positions x_i = i / (kAlbedoMu - 1) (cosines albedo_node(i, alpha_j))
/// and rows j, interpolated bicubically in (x, row coordinate). A lookup at (mu, alpha) maps mu by
/// the axis at alpha itself, so that the grazing feature, which scales with alpha, stays in
/// place between rows.
class SpecularAlbedoTable {
 public:
  /// The row weights for one alpha.
  struct Rows {
    int j;  // first of the four rows (in the padded table)
    std::array<float, 4> w;
    float alpha;
  };

  SpecularAlbedoTable() {
    // Lattice point k: azimuth (k + 1/2) / N of half a turn, height t = {(k g + 1/2) / N} mapped
    // to the sampler's u2 = 1 - (1 - t)^1.5 with weight du2/dt, the weights normalised to sum
    // to 1 so that a constant integrand is exact. The map spreads the points near the cap's
    // rim, where the reflected directions cross the horizon.
    struct Point {
      float cos_phi, sin_phi, u2, weight;
    };
    std::array<Point, kLatticeSize> lattice;
    double weight_sum = 0;
    for (int k = 0; k < kLatticeSize; ++k) {
      double phi = kPi * (k + 0.5) / kLatticeSize;
      double t = std::fmod((double(k) * kLatticeStep + 0.5) / kLatticeSize, 1.0);
      double s = std::sqrt(1 - t);
      lattice[k] = {float(std::cos(phi)), float(std::sin(phi)), float(1 - (1 - t) * s), float(s)};
      weight_sum += s;
    }
    for (Point& p : lattice) p.weight = float(p.weight / weight_sum);
    for (int j = 0; j < kAlbedoAlpha; ++j) {
      const float alpha = albedo_row_alpha(j), a2 = alpha * alpha;
      for (int i = 0; i < kAlbedoMu; ++i) {
        const float mu = albedo_node(i, alpha);
        const Vec3 wo(safe_sqrt(1 - mu * mu), 0, mu);
        const VisibleNormals visible(wo, alpha);
        const float lambda_o = std::sqrt(a2 + (1 - a2) * mu * mu);
        double sum = 0;
        for (const Point& p : lattice) {
          Vec3 h = visible.sample_unnormalised(p.cos_phi, p.sin_phi, p.u2);
          float length2 = dot(h, h), wo_h = dot(wo, h);
          float cos_i = 2 * wo_h * h.z / length2 - mu;  // reflect(wo, normalize(h)).z
          if (!(cos_i > 0)) continue;                   // below the horizon, or no normal (0 / 0)
          float cos_h = wo_h / std::sqrt(length2);
          sum += p.weight * schlick(kDielectricF0, cos_h) * vndf_weight(mu, lambda_o, cos_i, a2);
        }
        e_[j + 1][i + 1] = float(sum);
      }
      // Ghost columns, extrapolated linearly, so that lookups need no end cases.
      e_[j + 1][0] = 2 * e_[j + 1][1] - e_[j + 1][2];
      e_[j + 1][kAlbedoMu + 1] = 2 * e_[j + 1][kAlbedoMu] - e_[j + 1][kAlbedoMu - 1];
      e_avg_[j + 1] = row_average(j + 1, alpha);
    }
    for (int i = 0; i < kAlbedoMu + 2; ++i) {
      e_[0][i] = 2 * e_[1][i] - e_[2][i];
      e_[kAlbedoAlpha + 1][i] = 2 * e_[kAlbedoAlpha][i] - e_[kAlbedoAlpha - 1][i];
    }
    e_avg_[0] = 2 * e_avg_[1] - e_avg_[2];
    e_avg_[kAlbedoAlpha + 1] = 2 * e_avg_[kAlbedoAlpha] - e_avg_[kAlbedoAlpha - 1];
  }

  static Rows rows(float alpha) {
    alpha = clamp(alpha, kMinAlpha, 1.0f);
    float x = albedo_row_coordinate(alpha);
    int j = std::min(int(x), kAlbedoAlpha - 2);
    return {j, catmull_rom_weights(x - j), alpha};
  }

  float e(float mu, const Rows& r) const {
    Column c = column(mu, r.alpha);
    float sum = 0;
    for (int a = 0; a < 4; ++a) sum += r.w[a] * at(r.j + a, c);
    return clamp(sum, 0.0f, 1.0f);
  }
  float e_avg(const Rows& r) const {
    float sum = 0;
    for (int a = 0; a < 4; ++a) sum += r.w[a] * e_avg_[r.j + a];
    return clamp(sum, 0.0f, 1.0f);
  }

 private:
  struct Column {
    int i;  // first of the four columns (in the padded table)
    std::array<float, 4> w;
  };
  static Column column(float mu, float alpha) {
    float x = albedo_axis(clamp(mu, 0.0f, 1.0f), alpha) * (kAlbedoMu - 1);
    int i = std::min(int(x), kAlbedoMu - 2);
    return {i, catmull_rom_weights(x - i)};
  }
  /// Row `padded_j` of the padded table at the column weights c.
  float at(int padded_j, const Column& c) const {
    const std::array<float, kAlbedoMu + 2>& v = e_[padded_j];
    return c.w[0] * v[c.i] + c.w[1] * v[c.i + 1] + c.w[2] * v[c.i + 2] + c.w[3] * v[c.i + 3];
  }

  /// 2 int_0^1 E(mu) mu dmu along one row (at its own alpha), by 8-point Gauss-Legendre on each
  /// interval between the row's nodes.
  float row_average(int padded_j, float alpha) const {
    static constexpr double kNode[8] = {
        -0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
        0.1834346424956498,  0.5255324099163290,  0.7966664774136267,  0.9602898564975363};
    static constexpr double kWeight[8] = {
        0.1012285362903763, 0.2223810344533745, 0.3137066458778873, 0.3626837833783620,
        0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
    double sum = 0, mu0 = 0;
    for (int i = 1; i < kAlbedoMu; ++i) {
      double mu1 = albedo_node(i, alpha);
      double c = 0.5 * (mu0 + mu1), h = 0.5 * (mu1 - mu0);
      for (int k = 0; k < 8; ++k) {
        double mu = c + h * kNode[k];
        sum += kWeight[k] * h * at(padded_j, column(float(mu), alpha)) * mu;
      }
      mu0 = mu1;
    }
    return float(2 * sum);
  }

  // Rows -1 .. kAlbedoAlpha and columns -1 .. kAlbedoMu, the first and last ones ghosts.
  std::array<std::array<float, kAlbedoMu + 2>, kAlbedoAlpha + 2> e_;
  std::array<float, kAlbedoAlpha + 2> e_avg_;
};

const SpecularAlbedoTable& specular_albedo_table() {
  static const SpecularAlbedoTable table;  // built once; thread-safe initialisation
  return table;
}

/// E and E_avg at one alpha.
struct SpecularAlbedo {
  const SpecularAlbedoTable& table;
  SpecularAlbedoTable::Rows rows;
  explicit SpecularAlbedo(float alpha)
      : table(specular_albedo_table()), rows(SpecularAlbedoTable::rows(alpha)) {}
  float e(float mu) const { return table.e(mu, rows); }
  float e_avg() const { return table.e_avg(rows); }
};

// ---- Glossy: glTF metallic-roughness -------------------------------------------------------

/// The parts of the Glossy BSDF that depend on wo alone (wo.z >= 0): the dielectric layer's
/// albedo at the material's alpha and the probability of sampling the specular lobe.
struct GlossyAtWo {
  const Bsdf& b;
  std::optional<SpecularAlbedo> albedo;  // absent for pure metal, which has no diffuse base
  float e_o = 0;                         // E(cos_o)
  float diffuse_scale_o = 0;             // (1 - E(cos_o)) / (1 - E_avg)
  float p_specular = 1;

  GlossyAtWo(const Bsdf& bsdf, float cos_o) : b(bsdf) {
    if (b.metallic >= 1) return;
    albedo.emplace(b.alpha);
    e_o = albedo->e(cos_o);
    diffuse_scale_o = (1 - e_o) / std::max(1 - albedo->e_avg(), 1e-3f);  // E_avg < 0.09
    // The lobes' reflectances at wo: the dielectric specular one from the table, the metal one
    // with Fresnel at the mirror configuration (v.h = cos_o); the diffuse base reflects
    // (1 - E(cos_o)) of the base colour.
    float diffuse = (1 - b.metallic) * (1 - e_o) * luminance(b.color);
    if (!(diffuse > 0)) return;
    float specular = (1 - b.metallic) * e_o + b.metallic * luminance(schlick(b.color, cos_o));
    p_specular = clamp(specular / (specular + diffuse), kMinLobeProb, 1 - kMinLobeProb);
  }

  /// f * cos_i for wi.z > 0, given the half vector h of (wo, wi) and D(h). The specular lobes
  /// are glTF's; the dielectric's diffuse base is scaled by what its specular layer does not
  /// reflect, (1 - E(mu_o)) (1 - E(mu_i)) / (1 - E_avg), in place of glTF's (1 - F(v.h)):
  /// reciprocal and energy conserving.
  Color eval(Vec3 wo, Vec3 wi, Vec3 h, float d) const {
    float fresnel_weight = schlick_weight(dot(wo, h));
    float specular = d * visibility_cos(wo.z, wi.z, b.alpha * b.alpha);  // D V cos_i
    Color metal = (b.color + (Color(1.0f) - b.color) * fresnel_weight) * specular;
    if (!albedo) return metal;
    float f_dielectric = kDielectricF0 + (1 - kDielectricF0) * fresnel_weight;
    float scale = diffuse_scale_o * (1 - albedo->e(wi.z));
    Color dielectric = b.color * (kInvPi * wi.z * scale) + Color(specular * f_dielectric);
    return lerp(dielectric, metal, b.metallic);
  }
  Color eval(Vec3 wo, Vec3 wi) const {
    Vec3 h = half_vector(wo, wi);
    return eval(wo, wi, h, ggx_d(h, b.alpha * b.alpha));
  }

  /// Mixture density of the specular (visible normals) and diffuse (cosine) strategies, given
  /// D(h) at the half vector of (wo, wi).
  float pdf(Vec3 wo, Vec3 wi, float d) const {
    float specular = vndf_reflection_pdf_from_d(wo.z, d, b.alpha * b.alpha);
    return p_specular * specular + (1 - p_specular) * warp::cosine_hemisphere_pdf(wi);
  }
  float pdf(Vec3 wo, Vec3 wi) const {
    return pdf(wo, wi, ggx_d(half_vector(wo, wi), b.alpha * b.alpha));
  }

  /// A direction, before it is checked to lie above the surface.
  Vec3 direction(Vec3 wo, float u_lobe, Vec2 u) const {
    if (u_lobe < p_specular) return reflect(wo, sample_vndf(wo, b.alpha, u));
    return warp::cosine_hemisphere(u);
  }
};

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
  return BsdfSample{refract_local(wo, eta, fr.cos_t), weight, 1 - fr.reflectance, true, true, eta};
}

// ---- Reflection models with a density -----------------------------------------------------

std::optional<BsdfSample> sample_glossy(const Bsdf& b, Vec3 wo, float u_lobe, Vec2 u) {
  Vec3 wo_up = upper(wo);
  GlossyAtWo glossy(b, wo_up.z);
  Vec3 wi = glossy.direction(wo_up, u_lobe, u);
  if (!(wi.z > 0)) return std::nullopt;
  Vec3 h = half_vector(wo_up, wi);
  float d = ggx_d(h, b.alpha * b.alpha);
  float pdf = glossy.pdf(wo_up, wi, d);
  Color value = glossy.eval(wo_up, wi, h, d);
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

Color Bsdf::eval_other(Vec3 wo, Vec3 wi) const {
  UpperPair p = to_upper(wo, wi);
  if (!p.reflects()) return Color(0.0f);
  switch (kind) {
    case MaterialKind::Lambertian:  // inline in bsdf.h
      return eval(wo, wi);
    case MaterialKind::Glossy:
      return GlossyAtWo(*this, p.wo.z).eval(p.wo, p.wi);
    case MaterialKind::Mirror:
    case MaterialKind::Dielectric:
      break;
  }
  return Color(0.0f);
}

float Bsdf::pdf_other(Vec3 wo, Vec3 wi) const {
  UpperPair p = to_upper(wo, wi);
  if (!p.reflects()) return 0;
  switch (kind) {
    case MaterialKind::Lambertian:  // inline in bsdf.h
      return pdf(wo, wi);
    case MaterialKind::Glossy:
      return GlossyAtWo(*this, p.wo.z).pdf(p.wo, p.wi);
    case MaterialKind::Mirror:
    case MaterialKind::Dielectric:
      break;
  }
  return 0;
}

std::optional<BsdfSample> Bsdf::sample_other(Vec3 wo, float u_lobe, Vec2 u, Transport mode) const {
  switch (kind) {
    case MaterialKind::Lambertian:  // inline in bsdf.h
      return sample(wo, u_lobe, u, mode);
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
      float e = metallic < 1 ? SpecularAlbedo(alpha).e(cos_o) : 0;
      Color dielectric = Color(e) + color * (1 - e);
      return saturate(lerp(dielectric, schlick(color, cos_o), metallic));
    }
  }
  return Color(0.0f);
}

float glossy_specular_albedo(float cos_o, float alpha) {
  return SpecularAlbedo(alpha).e(std::fabs(cos_o));
}

float glossy_specular_albedo_average(float alpha) { return SpecularAlbedo(alpha).e_avg(); }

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
