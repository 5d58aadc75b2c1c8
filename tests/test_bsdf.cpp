// Tests of core/bsdf: sampling against the density (chi-square), sample weights, energy (white
// furnace, the glossy BSDF's albedo scaling and its albedo table), reciprocity, the delta BSDFs
// and the Fresnel equations, and robustness at degenerate inputs.
// Every statistical test states its significance level; seeds are fixed, so outcomes are
// deterministic.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "core/bsdf.h"
#include "core/rng.h"
#include "core/warp.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr float kDegree = kPi / 180;
constexpr float kOneMinusEps = 0x1.fffffep-1f;
const Color kTint{0.9f, 0.5f, 0.2f};

Vec3 direction_at(float theta_deg, float phi_deg = 0) {
  float t = theta_deg * kDegree, p = phi_deg * kDegree;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

Bsdf make_bsdf(MaterialKind kind, Color color, float roughness = 1, float metallic = 0,
               float ior = 1.5f) {
  Material m;
  m.kind = kind;
  m.base_color = color;
  m.roughness = roughness;
  m.metallic = metallic;
  m.ior = ior;
  return Bsdf::from_material(m);
}
Bsdf lambertian(Color c) { return make_bsdf(MaterialKind::Lambertian, c); }
Bsdf glossy(float roughness, float metallic, Color c = kTint) {
  return make_bsdf(MaterialKind::Glossy, c, roughness, metallic);
}
Bsdf dielectric(float ior, Color c = Color(1.0f)) {
  return make_bsdf(MaterialKind::Dielectric, c, 0, 0, ior);
}

bool finite_non_negative(Color c) { return is_finite(c) && min_component(c) >= 0; }
bool finite_non_negative(float v) { return std::isfinite(v) && v >= 0; }

// ---- Quadrature over a chart of the sphere ---------------------------------------------------

struct Rect {
  double t0, t1, p0, p1;
};

/// Spherical coordinates (t, phi) around a centre direction above the surface, the polar
/// angle graded logarithmically, theta = s (e^(t L) - 1) with t in [0, 1]: bins resolve a lobe
/// of angular width ~s around the centre as well as the rest of the sphere (this is the finer
/// binning for low roughness: the scale follows alpha).
class LobeChart {
 public:
  LobeChart(Vec3 centre, double scale, int nt, int nphi)
      : frame_(centre), scale_(scale), log_range_(std::log1p(kPi / scale)), nt_(nt), nphi_(nphi) {}

  int bins() const { return nt_ * nphi_; }
  Rect rect(int bin) const {
    int i = bin / nphi_, j = bin % nphi_;
    double dp = 2 * kPi / nphi_;
    return {double(i) / nt_, double(i + 1) / nt_, j * dp, (j + 1) * dp};
  }
  double theta(double t) const { return scale_ * std::expm1(t * log_range_); }
  double t_of(double theta) const { return std::log1p(theta / scale_) / log_range_; }
  Vec3 direction(double t, double phi) const {
    double th = theta(t);
    Vec3 local(float(std::sin(th) * std::cos(phi)), float(std::sin(th) * std::sin(phi)),
               float(std::cos(th)));
    return normalize(frame_.to_world(local));
  }
  /// Solid angle per unit t and phi.
  double area_element(double t) const {
    double dtheta_dt = scale_ * log_range_ * std::exp(t * log_range_);
    return std::sin(theta(t)) * dtheta_dt;
  }
  /// Where the meridian phi crosses the horizon: z = A cos(theta) + B sin(theta) with
  /// A = centre.z > 0 vanishes once on (0, pi); directions with smaller t are above.
  double t_horizon(double phi) const {
    double a = frame_.n.z, b = std::cos(phi) * frame_.s.z + std::sin(phi) * frame_.t.z;
    return t_of(std::atan2(a, -b));
  }
  /// The phi in (p0, p1) at which the horizon crosses the rectangle's edges t = t0 or t = t1:
  /// there the part of the rectangle above the horizon changes shape.
  std::vector<double> horizon_breaks(const Rect& r) const {
    std::vector<double> breaks = {r.p0};
    double a = frame_.n.z, big_r = std::hypot(double(frame_.s.z), double(frame_.t.z));
    double phi_star = std::atan2(double(frame_.t.z), double(frame_.s.z));
    for (double t : {r.t0, r.t1}) {
      double th = theta(t);
      if (th <= 0 || th >= kPi || big_r == 0) continue;
      double c = -a / std::tan(th) / big_r;  // cos(phi - phi_star) on the crossing
      if (std::fabs(c) > 1) continue;
      for (double sign : {-1.0, 1.0}) {
        double phi = std::remainder(phi_star + sign * std::acos(c), 2 * kPi);
        if (phi < 0) phi += 2 * kPi;
        if (phi > r.p0 && phi < r.p1) breaks.push_back(phi);
      }
    }
    breaks.push_back(r.p1);
    std::sort(breaks.begin(), breaks.end());
    return breaks;
  }
  int bin_of(Vec3 w) const {
    Vec3 l = frame_.to_local(w);
    double th = std::atan2(std::hypot(double(l.x), double(l.y)), double(l.z));
    double phi = std::atan2(double(l.y), double(l.x));
    if (phi < 0) phi += 2 * kPi;
    int i = std::min(int(t_of(th) * nt_), nt_ - 1);
    int j = std::min(int(phi / (2 * kPi) * nphi_), nphi_ - 1);
    return i * nphi_ + j;
  }

 private:
  Frame frame_;
  double scale_, log_range_;
  int nt_, nphi_;
};

/// 4-point Gauss-Legendre rule per axis on a rectangle.
template <class F>
double gauss_rect(const F& f, const Rect& r) {
  static constexpr double kNode[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                      0.8611363115940526};
  static constexpr double kWeight[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                        0.3478548451374538};
  double ht = 0.5 * (r.t1 - r.t0), hp = 0.5 * (r.p1 - r.p0);
  double ct = 0.5 * (r.t0 + r.t1), cp = 0.5 * (r.p0 + r.p1), sum = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b)
      sum += kWeight[a] * kWeight[b] * f(ct + ht * kNode[a], cp + hp * kNode[b]);
  return sum * ht * hp;
}

std::array<Rect, 4> quarters(const Rect& r) {
  double tm = 0.5 * (r.t0 + r.t1), pm = 0.5 * (r.p0 + r.p1);
  return {Rect{r.t0, tm, r.p0, pm}, Rect{tm, r.t1, r.p0, pm}, Rect{r.t0, tm, pm, r.p1},
          Rect{tm, r.t1, pm, r.p1}};
}

/// Adaptive quadrisection: refines where the rule disagrees with its four halves, which
/// happens where the density is cut off at the horizon.
template <class F>
double integrate_adaptive(const F& f, const Rect& r, double coarse, double tol, int depth) {
  std::array<Rect, 4> q = quarters(r);
  std::array<double, 4> part;
  double fine = 0;
  for (int k = 0; k < 4; ++k) fine += part[k] = gauss_rect(f, q[k]);
  if (depth == 0 || std::fabs(fine - coarse) <= tol) return fine;
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += integrate_adaptive(f, q[k], part[k], tol / 2, depth - 1);
  return sum;
}

/// Probability mass of pdf(wo, .) in every bin of the chart, for a reflection BSDF. The part
/// of a bin above the horizon is mapped onto a rectangle, t = t0 + u (t_end(phi) - t0), so that
/// the density's cut-off at the horizon is an edge of the domain and not inside it.
std::vector<double> bin_masses(const Bsdf& b, Vec3 wo, const LobeChart& chart) {
  std::vector<double> mass(chart.bins());
  for (int i = 0; i < chart.bins(); ++i) {
    const Rect r = chart.rect(i);
    auto density = [&](double u, double phi) {
      double t_end = std::min(r.t1, chart.t_horizon(phi));
      if (t_end <= r.t0) return 0.0;
      double t = r.t0 + u * (t_end - r.t0);
      return double(b.pdf(wo, chart.direction(t, phi))) * chart.area_element(t) * (t_end - r.t0);
    };
    std::vector<double> breaks = chart.horizon_breaks(r);
    mass[i] = 0;
    for (size_t k = 0; k + 1 < breaks.size(); ++k) {
      const Rect domain{0, 1, breaks[k], breaks[k + 1]};
      double coarse = gauss_rect(density, domain);
      mass[i] += integrate_adaptive(density, domain, coarse, 1e-9 + 1e-6 * coarse, 9);
    }
  }
  return mass;
}

double total(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s;
}

LobeChart chart_for(const Bsdf& b, Vec3 wo) {
  Vec3 mirror(-wo.x, -wo.y, wo.z);
  double scale = b.kind == MaterialKind::Glossy ? std::min(double(b.alpha), 1.0) : 1.0;
  return LobeChart(mirror, scale, 16, 24);
}

// ---- Chi-square goodness of fit of sample() against pdf() ------------------------------------

struct FitCase {
  MaterialKind kind;
  float theta_deg, roughness, metallic;
};

std::string case_name(const FitCase& c) {
  auto num = [](float v) { return std::to_string(int(std::lround(v * 100))); };
  std::string kind = c.kind == MaterialKind::Glossy ? "Glossy" : "Lambertian";
  return kind + "_theta" + std::to_string(int(c.theta_deg)) + "_rough" + num(c.roughness) +
         "_metal" + num(c.metallic);
}

Bsdf bsdf_for(const FitCase& c) {
  return c.kind == MaterialKind::Glossy ? glossy(c.roughness, c.metallic) : lambertian(kTint);
}

constexpr float kAngles[] = {0, 30, 60, 85};
constexpr float kRoughness[] = {0.05f, 0.2f, 0.5f, 1.0f};
constexpr float kMetallic[] = {0, 0.5f, 1};

std::vector<FitCase> fit_cases() {
  std::vector<FitCase> cases;
  for (float th : kAngles) cases.push_back({MaterialKind::Lambertian, th, 1, 0});
  for (float th : kAngles)
    for (float r : kRoughness)
      for (float m : kMetallic) cases.push_back({MaterialKind::Glossy, th, r, m});
  return cases;
}

class SampleFit : public testing::TestWithParam<FitCase> {};

// H0: sample() draws directions with density pdf(); directions it fails to return (below the
// horizon) form one more cell with expectation 1 - integral(pdf). 1e6 samples, 16 x 24 bins,
// bins with expected count < 5 pooled. Family-wise significance 0.01, Sidak-corrected over all
// cases.
TEST_P(SampleFit, ChiSquare) {
  const FitCase c = GetParam();
  const Bsdf b = bsdf_for(c);
  const Vec3 wo = direction_at(c.theta_deg, 30);
  const LobeChart chart = chart_for(b, wo);
  constexpr int kSamples = 1'000'000;

  std::vector<double> observed(chart.bins() + 1, 0.0);
  Pcg32 rng(0x5eed + uint64_t(c.theta_deg * 7 + c.roughness * 1000 + c.metallic * 10));
  for (int i = 0; i < kSamples; ++i) {
    float u_lobe = rng.next_float();
    std::optional<BsdfSample> s = b.sample(wo, u_lobe, rng.next_2d());
    observed[s ? chart.bin_of(s->wi) : chart.bins()] += 1;
  }
  std::vector<double> mass = bin_masses(b, wo, chart);
  std::vector<double> expected(mass.size() + 1);
  for (size_t i = 0; i < mass.size(); ++i) expected[i] = mass[i] * kSamples;
  // A float-degenerate direction (e.g. exactly on the horizon) may fail with probability
  // ~1e-7 even where no mass is missing: allow one such failure per million.
  expected.back() = std::max(1e-6, 1 - total(mass)) * kSamples;

  test::ChiSquareResult r = test::chi_square(observed, expected);
  const double alpha = test::sidak(0.01, int(fit_cases().size()));
  EXPECT_GT(r.p_value, alpha) << r.message;
}

INSTANTIATE_TEST_SUITE_P(Bsdf, SampleFit, testing::ValuesIn(fit_cases()),
                         [](const testing::TestParamInfo<FitCase>& info) {
                           return case_name(info.param);
                         });

// ---- Sample weights and the returned density --------------------------------------------------

// Deterministic: weight == eval / pdf and the reported pdf == pdf(), relative 1e-3, for every
// fit case and for wo mirrored below the surface (two-sided use).
TEST(Bsdf, SampleWeightIsEvalOverPdf) {
  for (const FitCase& c : fit_cases()) {
    const Bsdf b = bsdf_for(c);
    Pcg32 rng(7);
    for (float side : {1.0f, -1.0f}) {
      Vec3 wo = direction_at(c.theta_deg, 30);
      wo.z *= side;
      for (int i = 0; i < 20000; ++i) {
        std::optional<BsdfSample> s = b.sample(wo, rng.next_float(), rng.next_2d());
        if (!s) continue;
        SCOPED_TRACE(case_name(c));
        float pdf = b.pdf(wo, s->wi);
        Color ratio = b.eval(wo, s->wi) / pdf;
        ASSERT_FALSE(s->delta);
        ASSERT_FALSE(s->transmission);
        ASSERT_GT(s->wi.z * wo.z, 0);
        ASSERT_NEAR(s->pdf, pdf, 1e-3f * pdf);
        for (int k = 0; k < 3; ++k)
          ASSERT_NEAR(s->weight[k], ratio[k], 1e-3f * max_component(ratio) + 1e-7f);
      }
    }
  }
}

// ---- Energy -----------------------------------------------------------------------------------

struct Estimate {
  std::array<double, 3> mean, sigma;  // sample mean and its standard error, per channel
};

/// Directional albedo integral(eval) by the BSDF's own sampling (failed samples count 0).
Estimate albedo_by_sampling(const Bsdf& b, Vec3 wo, int n, uint64_t seed) {
  Pcg32 rng(seed);
  std::array<std::vector<double>, 3> w;
  for (auto& channel : w) channel.reserve(n);
  for (int i = 0; i < n; ++i) {
    std::optional<BsdfSample> s = b.sample(wo, rng.next_float(), rng.next_2d());
    for (int k = 0; k < 3; ++k) w[k].push_back(s ? s->weight[k] : 0.0);
  }
  Estimate e;
  for (int k = 0; k < 3; ++k) {
    test::MeanVar mv = test::mean_var(w[k]);
    e.mean[k] = mv.mean;
    e.sigma[k] = mv.standard_error();
  }
  return e;
}

constexpr float kFurnaceAngles[] = {0, 20, 40, 60, 80, 85, 89};

/// Albedo of the glossy BSDF with a white base at theta_deg, 2e5 samples; memoised, since the
/// white furnace and the albedo-scaling test below share the metallic-0 cases.
const Estimate& white_glossy_albedo(float roughness, float metallic, float theta_deg) {
  static std::map<std::array<float, 3>, Estimate> cache;
  auto [it, inserted] = cache.try_emplace({roughness, metallic, theta_deg});
  if (inserted) {
    it->second = albedo_by_sampling(glossy(roughness, metallic, Color(1.0f)),
                                    direction_at(theta_deg), 200000, 3);
  }
  return it->second;
}

// White furnace: albedo <= 1 + 3 sigma per channel (one-sided, ~0.13% per check), plus 1e-5 for
// float rounding in weights that are exactly 1 in theory, for every roughness and metallic from
// normal incidence to 89 degrees. 2e5 samples per case. (glTF's literal fresnel_mix fails this
// beyond ~45 degrees, e.g. 1.35 at 80 and 1.84 at 89 degrees for roughness 0.05 metallic 0; the
// albedo-scaled coupling of docs/bsdfs.md does not.)
TEST(Bsdf, GlossyWhiteFurnace) {
  for (float r : kRoughness)
    for (float m : kMetallic)
      for (float th : kFurnaceAngles) {
        const Estimate& e = white_glossy_albedo(r, m, th);
        for (int k = 0; k < 3; ++k)
          EXPECT_LE(e.mean[k], 1 + 3 * e.sigma[k] + 1e-5)
              << "roughness " << r << " metallic " << m << " theta " << th;
      }
}

// The albedo scaling does what it claims: for metallic 0 the directional albedo is
// E(mu_o) + (1 - E(mu_o)) * base per channel, E from the table (glossy_specular_albedo). The
// specular lobe contributes its true albedo and the diffuse base exactly (1 - E_table(mu_o)) times
// the base colour, so this checks the table at mu_o as well, to the test's resolution (3 sigma is
// 4e-4 to 2e-3 here; the table is within 7e-4 at these angles, docs/bsdfs.md). Two-sided, within
// 3 sigma (~0.27% per check) plus 1e-5; a white base (albedo then exactly 1) and the tint, 2e5
// samples per case.
TEST(Bsdf, GlossyDielectricAlbedoIsSpecularPlusScaledBase) {
  for (float r : kRoughness)
    for (Color base : {Color(1.0f), kTint})
      for (float th : kFurnaceAngles) {
        const Bsdf b = glossy(r, 0, base);
        const Vec3 wo = direction_at(th);
        const double e = glossy_specular_albedo(wo.z, b.alpha);
        const Estimate est = base == Color(1.0f) ? white_glossy_albedo(r, 0, th)
                                                 : albedo_by_sampling(b, wo, 200000, 4);
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(est.mean[k], e + (1 - e) * base[k], 3 * est.sigma[k] + 1e-5)
              << "roughness " << r << " theta " << th << " channel " << k;
      }
}

/// E(mu_o) of the glossy BSDF's dielectric specular lobe, estimated independently of the table's
/// quadrature and of the visible-normal sampler: the integrand is eval() of the BSDF with a black
/// base and metallic 0 (exactly that lobe), the samples are GGX normals h drawn from D(h) cos(h)
/// by pseudo-random numbers, reflected about h; wi has density D cos(h) / (4 wo.h) where wo.h > 0
/// (the normals facing away from wo contribute 0). With cosine_wo, wo is drawn cosine-weighted
/// for each sample instead, and the mean is E_avg.
Estimate specular_albedo_by_normal_sampling(float roughness, Vec3 wo, int n, uint64_t seed,
                                            bool cosine_wo = false) {
  const Bsdf b = glossy(roughness, 0, Color(0.0f));
  const double a2 = double(b.alpha) * b.alpha;
  Pcg32 rng(seed);
  std::vector<double> w(n);
  for (double& v : w) {
    if (cosine_wo) wo = warp::cosine_hemisphere(rng.next_2d());
    Vec2 u = rng.next_2d();
    double cos2 = (1 - u.y) / (1 + (a2 - 1) * u.y), sin2 = 1 - cos2, phi = 2 * kPi * u.x;
    Vec3 h(float(std::sqrt(sin2) * std::cos(phi)), float(std::sqrt(sin2) * std::sin(phi)),
           float(std::sqrt(cos2)));
    Vec3 wi = reflect(wo, h);
    double wo_h = dot(wo, h);
    v = 0;
    if (!(wo_h > 0) || !(wi.z > 0)) continue;
    double t = sin2 + a2 * cos2, d = a2 / (kPi * t * t);
    v = b.eval(wo, wi).y / (d * std::sqrt(cos2) / (4 * wo_h));
  }
  test::MeanVar mv = test::mean_var(w);
  return {{mv.mean, mv.mean, mv.mean},
          {mv.standard_error(), mv.standard_error(), mv.standard_error()}};
}

// The albedo table against that independent estimate at cosines and alphas off the table's
// grid: |E_table - E_estimate| <= 3 sigma + 1e-3 (two-sided, ~0.27% per check; 1e-3 is the
// stated accuracy of the table for mu >= 0.0175, docs/bsdfs.md), and the same for E_avg.
// 4e5 samples per point.
TEST(Bsdf, GlossySpecularAlbedoTableMatchesMonteCarlo) {
  struct Point {
    float cos_o, roughness;
  };
  const Point points[] = {{0.93f, 0.06f}, {0.71f, 0.13f},  {0.47f, 0.29f}, {0.26f, 0.41f},
                          {0.12f, 0.2f},  {0.055f, 0.66f}, {0.03f, 0.09f}, {0.2f, 0.93f}};
  for (const Point& p : points) {
    const Vec3 wo(std::sqrt(1 - p.cos_o * p.cos_o), 0, p.cos_o);
    const float alpha = glossy(p.roughness, 0).alpha;
    Estimate e = specular_albedo_by_normal_sampling(p.roughness, wo, 400000, 31);
    EXPECT_NEAR(glossy_specular_albedo(p.cos_o, alpha), e.mean[0], 3 * e.sigma[0] + 1e-3)
        << "cos " << p.cos_o << " roughness " << p.roughness;
  }
  for (float r : {0.07f, 0.37f, 0.81f}) {
    Estimate e = specular_albedo_by_normal_sampling(r, Vec3(0, 0, 1), 400000, 32, true);
    EXPECT_NEAR(glossy_specular_albedo_average(glossy(r, 0).alpha), e.mean[0],
                3 * e.sigma[0] + 1e-3)
        << "roughness " << r;
  }
}

// Deterministic: E_avg is the cosine-weighted mean of the table's own E, 2 int E(mu) mu dmu
// (midpoint rule, 2e4 intervals), to 2e-5, on and between the table's rows: the condition under
// which the scaled diffuse base integrates to (1 - E(mu_o)) times the base colour. E in [0, 1].
TEST(Bsdf, GlossySpecularAlbedoAverageIsConsistent) {
  for (float alpha : {1e-3f, 2.7e-3f, 0.01f, 0.0437f, 0.1f, 0.25f, 0.61f, 1.0f}) {
    const int n = 20000;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      double mu = (i + 0.5) / n;
      float e = glossy_specular_albedo(float(mu), alpha);
      ASSERT_GE(e, 0);
      ASSERT_LE(e, 1);
      sum += 2 * mu * e / n;
    }
    EXPECT_NEAR(glossy_specular_albedo_average(alpha), sum, 2e-5) << "alpha " << alpha;
  }
}

// Lambertian white albedo == 1: by its own sampling (weights are exactly the albedo) and, as an
// independent check of eval's normalisation, by uniform hemisphere sampling: two-sided
// one-sample t-test at significance 0.01 (Sidak over the angles), 1e5 samples each.
TEST(Bsdf, LambertianWhiteAlbedoIsOne) {
  const Bsdf b = lambertian(Color(1.0f));
  const float angles[] = {0, 30, 60, 85, 89.9f};
  const double alpha = test::sidak(0.01, 5);
  for (float th : angles) {
    Vec3 wo = direction_at(th);
    Estimate e = albedo_by_sampling(b, wo, 100000, 11);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(e.mean[k], 1.0, 3 * e.sigma[k] + 1e-5);
    Pcg32 rng(12);
    std::vector<double> values(100000);
    for (double& v : values) {
      Vec3 wi = warp::uniform_hemisphere(rng.next_2d());
      v = b.eval(wo, wi).y / warp::uniform_hemisphere_pdf(wi);
    }
    EXPECT_GT(test::t_test_one_sample(values, 1.0), alpha) << "theta " << th;
  }
}

// Deterministic: spot values of the formulas in the mirror configuration, where h = n so that
// D = 1 / (pi alpha^2) and V = 0.5 / (2 cos sqrt(cos^2 (1 - alpha^2) + alpha^2)), and
// F = F0 + (1 - F0)(1 - cos)^5 with v.h = cos: the specular lobes are glTF's, the dielectric's
// diffuse base is base / pi (1 - E(cos))^2 / (1 - E_avg) instead of glTF's (1 - F) base / pi.
// Relative 1e-5.
TEST(Bsdf, GlossyMatchesItsFormulasInTheMirrorConfiguration) {
  for (float th : {0.0f, 45.0f, 70.0f})
    for (float r : {0.2f, 0.5f, 1.0f})
      for (float m : kMetallic) {
        const Bsdf b = glossy(r, m);
        const Vec3 wo = direction_at(th, 20), wi(-wo.x, -wo.y, wo.z);
        const double c = wo.z, a2 = double(r) * r * r * r, w = std::pow(1 - c, 5);
        const double d = 1 / (kPi * a2), v = 0.5 / (2 * c * std::sqrt(c * c * (1 - a2) + a2));
        const double f_dielectric = 0.04 + 0.96 * w;
        const double e = glossy_specular_albedo(wo.z, b.alpha);
        const double diffuse_scale =
            (1 - e) * (1 - e) / (1 - glossy_specular_albedo_average(b.alpha));
        for (int k = 0; k < 3; ++k) {
          double base = kTint[k];
          double dielectric = diffuse_scale * base / kPi + f_dielectric * d * v;
          double metal = (base + (1 - base) * w) * d * v;
          double expect = ((1 - m) * dielectric + m * metal) * c;
          EXPECT_NEAR(b.eval(wo, wi)[k], expect, 1e-5 * expect)
              << "theta " << th << " roughness " << r << " metallic " << m;
        }
      }
}

// Deterministic: away from the mirror configuration the dielectric specular lobe is still glTF's
// F(v.h) D V cos_i (a black base leaves only that lobe), relative 1e-4, over 2e4 random pairs per
// roughness.
TEST(Bsdf, GlossySpecularLobeIsGltfs) {
  Pcg32 rng(6);
  for (float r : {0.2f, 0.5f, 1.0f}) {
    const Bsdf b = glossy(r, 0, Color(0.0f));
    const double a2 = double(b.alpha) * b.alpha;
    for (int i = 0; i < 20000; ++i) {
      Vec3 wo = warp::uniform_hemisphere(rng.next_2d()),
           wi = warp::uniform_hemisphere(rng.next_2d());
      if (wo.z < 1e-3f || wi.z < 1e-3f) continue;
      Vec3 h = normalize(wo + wi);
      double co = wo.z, ci = wi.z;
      double t = double(h.x) * h.x + double(h.y) * h.y + a2 * h.z * h.z;  // sin^2 + a2 cos^2
      double d = a2 / (kPi * t * t);
      double v =
          0.5 / (ci * std::sqrt(co * co * (1 - a2) + a2) + co * std::sqrt(ci * ci * (1 - a2) + a2));
      double f = 0.04 + 0.96 * std::pow(1 - double(dot(wo, h)), 5);
      double expect = f * d * v * ci;
      ASSERT_NEAR(b.eval(wo, wi).y, expect, 1e-4 * expect) << "roughness " << r;
    }
  }
}

// ---- Reciprocity and normalisation ------------------------------------------------------------

// Deterministic: f(wo, wi) == f(wi, wo), i.e. eval(wo, wi) / cos_i == eval(wi, wo) / cos_o,
// relative 1e-4, over 2e4 random pairs per BSDF; the glossy ones include roughness between the
// albedo table's rows (the scaled diffuse base (1 - E(mu_o)) (1 - E(mu_i)) is symmetric).
TEST(Bsdf, ReflectionIsReciprocal) {
  std::vector<Bsdf> bsdfs = {lambertian(kTint)};
  for (float r : {0.05f, 0.2f, 0.33f, 0.5f, 1.0f})
    for (float m : kMetallic) bsdfs.push_back(glossy(r, m));
  bsdfs.push_back(glossy(0.05f, 0, Color(1.0f)));
  bsdfs.push_back(glossy(0.71f, 0.3f, Color(1.0f)));
  Pcg32 rng(5);
  for (const Bsdf& b : bsdfs) {
    for (int i = 0; i < 20000; ++i) {
      Vec3 wo = warp::uniform_hemisphere(rng.next_2d()),
           wi = warp::uniform_hemisphere(rng.next_2d());
      if (wo.z < 1e-3f || wi.z < 1e-3f) continue;
      Color a = b.eval(wo, wi) / wi.z, c = b.eval(wi, wo) / wo.z;
      for (int k = 0; k < 3; ++k)
        ASSERT_NEAR(a[k], c[k], 1e-4f * std::max(a[k], c[k]) + 1e-9f)
            << "alpha " << b.alpha << " metallic " << b.metallic;
    }
  }
}

// Deterministic up to quadrature error (< 1e-5): integral(pdf) <= 1; == 1 for Lambertian; for
// glossy the missing mass is what falls below the horizon, nearly nothing for a narrow lobe at
// moderate incidence. That the missing mass matches sample()'s failure rate is checked by the
// chi-square test's extra cell.
TEST(Bsdf, PdfIntegratesToAtMostOne) {
  for (const FitCase& c : fit_cases()) {
    const Bsdf b = bsdf_for(c);
    const Vec3 wo = direction_at(c.theta_deg, 30);
    double mass = total(bin_masses(b, wo, chart_for(b, wo)));
    SCOPED_TRACE(case_name(c));
    EXPECT_LE(mass, 1 + 1e-4);
    if (c.kind == MaterialKind::Lambertian) {
      EXPECT_NEAR(mass, 1, 1e-4);
    }
    if (c.kind == MaterialKind::Glossy && c.roughness <= 0.2f && c.theta_deg <= 60) {
      EXPECT_GT(mass, 0.99);
    }
  }
}

// ---- Mirror -----------------------------------------------------------------------------------

// Deterministic: wi is the exact reflection, weight == colour at every angle, pdf 1, delta.
TEST(Bsdf, MirrorReflectsExactly) {
  const Bsdf b = make_bsdf(MaterialKind::Mirror, kTint, 0, 1);
  EXPECT_TRUE(b.is_delta());
  Pcg32 rng(9);
  for (float th : {0.0f, 10.0f, 45.0f, 80.0f, 89.9f, 100.0f})
    for (float phi : {0.0f, 77.0f, 200.0f}) {
      Vec3 wo = direction_at(th, phi);
      std::optional<BsdfSample> s = b.sample(wo, rng.next_float(), rng.next_2d());
      ASSERT_TRUE(s);
      EXPECT_EQ(s->wi, Vec3(-wo.x, -wo.y, wo.z));
      EXPECT_EQ(s->weight, kTint);
      EXPECT_EQ(s->pdf, 1.0f);
      EXPECT_TRUE(s->delta);
      EXPECT_FALSE(s->transmission);
      EXPECT_EQ(b.eval(wo, s->wi), Color(0.0f));
      EXPECT_EQ(b.pdf(wo, s->wi), 0.0f);
    }
}

// ---- Dielectric -------------------------------------------------------------------------------

struct DielectricCase {
  float ior, theta_deg;  // theta > 90: arriving from inside
};
const DielectricCase kDielectricCases[] = {{1.5f, 0},   {1.5f, 30},   {1.5f, 60},  {1.5f, 80},
                                           {1.5f, 89},  {1.5f, 180},  {1.5f, 160}, {1.5f, 140},
                                           {1.33f, 45}, {1.33f, 135}, {2.4f, 70},  {2.4f, 170}};

// Reflection frequency == F: two-sided binomial z-test, 2e5 samples per case, significance
// 1e-3 Sidak-corrected over the cases (all below the critical angle).
TEST(Bsdf, DielectricReflectsWithFresnelProbability) {
  const double alpha = test::sidak(1e-3, int(std::size(kDielectricCases)));
  for (const DielectricCase& c : kDielectricCases) {
    const Bsdf b = dielectric(c.ior, kTint);
    const Vec3 wo = direction_at(c.theta_deg, 40);
    const double f = fresnel_dielectric(wo.z, c.ior).reflectance;
    ASSERT_GT(f, 0);
    ASSERT_LT(f, 1);
    Pcg32 rng(21);
    const int n = 200000;
    int reflected = 0;
    for (int i = 0; i < n; ++i) {
      std::optional<BsdfSample> s = b.sample(wo, rng.next_float(), rng.next_2d());
      ASSERT_TRUE(s);
      ASSERT_TRUE(s->delta);
      reflected += !s->transmission;
    }
    double z = (reflected - n * f) / std::sqrt(n * f * (1 - f));
    EXPECT_GT(test::z_two_sided_p(z), alpha) << "ior " << c.ior << " theta " << c.theta_deg;
  }
}

// Deterministic: from inside beyond the critical angle every sample reflects, weight 1, pdf 1.
TEST(Bsdf, DielectricTotalInternalReflection) {
  const Bsdf b = dielectric(1.5f, kTint);
  const float critical = std::asin(1 / 1.5f) / kDegree;  // 41.8 degrees
  Pcg32 rng(22);
  for (float th : {critical + 0.1f, 50.0f, 70.0f, 89.0f, 90.0f}) {
    Vec3 wo = direction_at(180 - th, 10);
    EXPECT_EQ(fresnel_dielectric(wo.z, 1.5f).reflectance, 1.0f);
    for (int i = 0; i < 1000; ++i) {
      std::optional<BsdfSample> s = b.sample(wo, rng.next_float(), rng.next_2d());
      ASSERT_TRUE(s);
      EXPECT_FALSE(s->transmission);
      EXPECT_EQ(s->wi, Vec3(-wo.x, -wo.y, wo.z));
      EXPECT_EQ(s->weight, Color(1.0f));
      EXPECT_EQ(s->pdf, 1.0f);
    }
  }
}

// Deterministic: refracted directions obey Snell's law (relative 1e-5), lie in the plane of
// incidence on the other side, are unit length; reflections are exact mirror directions.
TEST(Bsdf, DielectricObeysSnellsLaw) {
  for (const DielectricCase& c : kDielectricCases) {
    const Bsdf b = dielectric(c.ior, kTint);
    const Vec3 wo = direction_at(c.theta_deg, 40);
    const bool outside = wo.z > 0;
    const float eta_i = outside ? 1 : c.ior, eta_t = outside ? c.ior : 1;
    Pcg32 rng(23);
    for (int i = 0; i < 200; ++i) {
      BsdfSample s = b.sample(wo, rng.next_float(), rng.next_2d()).value();
      EXPECT_NEAR(length(s.wi), 1, 1e-6f);
      if (!s.transmission) {
        EXPECT_EQ(s.wi, Vec3(-wo.x, -wo.y, wo.z));
        continue;
      }
      float sin_i = std::hypot(wo.x, wo.y), sin_t = std::hypot(s.wi.x, s.wi.y);
      EXPECT_NEAR(eta_i * sin_i, eta_t * sin_t, 1e-5f * std::max(1.0f, eta_i * sin_i));
      EXPECT_LT(s.wi.z * wo.z, 0);
      EXPECT_NEAR(s.wi.x * wo.y - s.wi.y * wo.x, 0, 1e-6f);  // coplanar with the normal
      EXPECT_LE(s.wi.x * wo.x + s.wi.y * wo.y, 0);           // on the far side of the normal
    }
  }
}

// Mean weight with colour 1: exactly 1 in Importance mode; F + (1 - F) / eta^2 in Radiance
// mode, within 3 standard errors (two-sided ~0.27% per case). 1e5 samples per case.
TEST(Bsdf, DielectricConservesEnergy) {
  for (const DielectricCase& c : kDielectricCases) {
    const Bsdf b = dielectric(c.ior);
    const Vec3 wo = direction_at(c.theta_deg, 40);
    const float eta = wo.z > 0 ? c.ior : 1 / c.ior;
    const double f = fresnel_dielectric(wo.z, c.ior).reflectance;
    const double radiance_mean = f + (1 - f) / (eta * eta);
    for (Transport mode : {Transport::Importance, Transport::Radiance}) {
      Pcg32 rng(24);
      std::vector<double> w(100000);
      for (double& v : w) v = b.sample(wo, rng.next_float(), rng.next_2d(), mode)->weight.y;
      test::MeanVar mv = test::mean_var(w);
      double expect = mode == Transport::Importance ? 1.0 : radiance_mean;
      EXPECT_NEAR(mv.mean, expect, 3 * mv.standard_error() + 1e-6)
          << "ior " << c.ior << " theta " << c.theta_deg;
    }
  }
}

// Deterministic: transmission is tinted by the colour, reflection is not.
TEST(Bsdf, DielectricTintsTransmissionOnly) {
  const Bsdf b = dielectric(1.5f, kTint);
  const Vec3 wo = direction_at(30);
  float f = fresnel_dielectric(wo.z, 1.5f).reflectance;
  BsdfSample r = b.sample(wo, 0.5f * f, {0.5f, 0.5f}, Transport::Importance).value();
  BsdfSample t = b.sample(wo, 0.5f * (1 + f), {0.5f, 0.5f}, Transport::Importance).value();
  EXPECT_FALSE(r.transmission);
  EXPECT_EQ(r.weight, Color(1.0f));
  EXPECT_NEAR(r.pdf, f, 1e-7f);
  EXPECT_TRUE(t.transmission);
  EXPECT_EQ(t.weight, kTint);
  EXPECT_NEAR(t.pdf, 1 - f, 1e-7f);
  EXPECT_EQ(b.eval(wo, t.wi), Color(0.0f));
  EXPECT_EQ(b.pdf(wo, t.wi), 0.0f);
}

// Deterministic: hand-computed values, 1e-6 absolute.
TEST(Fresnel, MatchesHandComputedValues) {
  EXPECT_NEAR(fresnel_dielectric(1, 1.5f).reflectance, 0.04f, 1e-6f);  // ((n-1)/(n+1))^2
  EXPECT_NEAR(fresnel_dielectric(-1, 1.5f).reflectance, 0.04f, 1e-6f);
  EXPECT_NEAR(fresnel_dielectric(1, 1.33f).reflectance, 0.0200593f, 1e-6f);
  EXPECT_NEAR(fresnel_dielectric(1, 1.5f).cos_t, 1.0f, 1e-6f);
  // Brewster angle tan(theta) = n: r_p = 0, so F = r_s^2 / 2 = ((n^2-1)/(n^2+1))^2 / 2 = 25/338.
  float brewster = std::atan(1.5f);
  Fresnel b = fresnel_dielectric(std::cos(brewster), 1.5f);
  EXPECT_NEAR(b.reflectance, 25.0f / 338.0f, 1e-6f);
  EXPECT_NEAR(b.cos_t, std::sin(brewster), 1e-6f);  // theta_i + theta_t = 90 degrees
  // 45 degrees: cos_t = sqrt(1 - 1/4.5); R_s = 0.0920134, R_p = 0.0084665.
  Fresnel f45 = fresnel_dielectric(std::cos(45 * kDegree), 1.5f);
  EXPECT_NEAR(f45.reflectance, 0.0502399f, 1e-6f);
  EXPECT_NEAR(f45.cos_t, 0.8819171f, 1e-6f);
  EXPECT_NEAR(fresnel_dielectric(std::cos(60 * kDegree), 1.5f).reflectance, 0.0891867f, 1e-6f);
  // Grazing from outside reflects everything; total internal reflection from inside.
  EXPECT_NEAR(fresnel_dielectric(0, 1.5f).reflectance, 1.0f, 1e-6f);
  Fresnel tir = fresnel_dielectric(-std::cos(60 * kDegree), 1.5f);
  EXPECT_EQ(tir.reflectance, 1.0f);
  EXPECT_EQ(tir.cos_t, 0.0f);
}

// Deterministic: the interface reflects the same from both sides, F(cos_i, eta) ==
// F(cos_t, 1/eta) == F(-cos_t, eta), 1e-5 absolute plus the float rounding of cos_t amplified
// by the ill-conditioning of the way back at grazing incidence; F in [0, 1].
TEST(Fresnel, IsSymmetricAcrossTheInterface) {
  for (float eta : {1.1f, 1.33f, 1.5f, 2.4f})
    for (int i = 1; i <= 200; ++i) {
      float cos_i = i / 200.0f;
      Fresnel f = fresnel_dielectric(cos_i, eta);
      ASSERT_GE(f.reflectance, 0);
      ASSERT_LE(f.reflectance, 1);
      float tol = 1e-5f + 5e-6f / cos_i;
      EXPECT_NEAR(fresnel_dielectric(f.cos_t, 1 / eta).reflectance, f.reflectance, tol);
      EXPECT_NEAR(fresnel_dielectric(-f.cos_t, eta).reflectance, f.reflectance, tol);
      EXPECT_NEAR(fresnel_dielectric(-f.cos_t, eta).cos_t, cos_i, 1e-4f);
    }
}

// ---- Construction and hints -------------------------------------------------------------------

// Deterministic: the material table's mapping.
TEST(Bsdf, FromMaterial) {
  Material m;
  m.kind = MaterialKind::Glossy;
  m.base_color = Color(0.5f, 0.25f, 1.0f);
  m.roughness = 0.5f;
  m.metallic = 0.3f;
  Bsdf b = Bsdf::from_material(m, Color(0.5f, 1.0f, 0.5f));
  EXPECT_EQ(b.kind, MaterialKind::Glossy);
  EXPECT_EQ(b.color, Color(0.25f, 0.25f, 0.5f));
  EXPECT_FLOAT_EQ(b.alpha, 0.25f);
  EXPECT_FLOAT_EQ(b.metallic, 0.3f);
  m.roughness = 0;
  EXPECT_FLOAT_EQ(Bsdf::from_material(m).alpha, 1e-3f);  // clamped away from 0
  m.kind = MaterialKind::Dielectric;
  m.ior = 1.7f;
  Bsdf d = Bsdf::from_material(m);
  EXPECT_TRUE(d.is_delta());
  EXPECT_TRUE(d.has_transmission());
  EXPECT_FLOAT_EQ(d.ior, 1.7f);
  EXPECT_EQ(d.color, m.base_color);
}

// Deterministic: albedo hints lie in [0, 1]; exact for Lambertian and Mirror.
TEST(Bsdf, AlbedoHint) {
  EXPECT_EQ(lambertian(kTint).albedo_hint(direction_at(30)), kTint);
  EXPECT_EQ(make_bsdf(MaterialKind::Mirror, kTint).albedo_hint(direction_at(30)), kTint);
  std::vector<Bsdf> bsdfs = {lambertian(Color(2.0f)), dielectric(1.5f, kTint),
                             dielectric(1.5f, Color(1.0f))};
  for (float r : kRoughness)
    for (float m : kMetallic) bsdfs.push_back(glossy(r, m, Color(1.0f)));
  for (const Bsdf& b : bsdfs)
    for (float th : {0.0f, 45.0f, 89.0f, 90.0f, 135.0f, 180.0f}) {
      Color h = b.albedo_hint(direction_at(th));
      EXPECT_TRUE(finite_non_negative(h));
      EXPECT_LE(max_component(h), 1.0f);
    }
  EXPECT_NEAR(dielectric(1.5f, Color(1.0f)).albedo_hint(direction_at(30)).x, 1.0f, 1e-6f);
}

// ---- Degenerate inputs ------------------------------------------------------------------------

std::vector<Vec3> sweep_directions() {
  std::vector<Vec3> dirs;
  for (float z :
       {1.0f, 0.5f, 1e-2f, 1e-4f, 1e-7f, 1e-30f, 0.0f, -0.0f, -1e-7f, -1e-4f, -0.5f, -1.0f}) {
    float r = safe_sqrt(1 - z * z);
    dirs.push_back({r, 0, z});
    dirs.push_back({-0.6f * r, 0.8f * r, z});
  }
  return dirs;
}

std::vector<Bsdf> sweep_bsdfs() {
  std::vector<Bsdf> bsdfs = {
      lambertian(kTint),       lambertian(Color(0.0f)), make_bsdf(MaterialKind::Mirror, kTint),
      dielectric(1.5f, kTint), dielectric(1.0f),        dielectric(0.5f)};
  for (float r : {0.0f, 0.01f, 0.05f, 0.2f, 0.5f, 1.0f})
    for (float m : kMetallic) {
      bsdfs.push_back(glossy(r, m));
      bsdfs.push_back(glossy(r, m, Color(0.0f)));
    }
  return bsdfs;
}

// Deterministic: eval, pdf, sample and albedo_hint are finite and non-negative for grazing,
// coincident, opposite and horizontal directions, alpha at its 1e-3 floor and extreme random
// numbers; eval > 0 implies pdf > 0; sampled directions are unit length and non-delta ones lie
// on wo's side.
TEST(Bsdf, DegenerateInputsStayFinite) {
  const std::vector<Vec3> dirs = sweep_directions();
  const float us[] = {0.0f, 1e-7f, 0.25f, 0.5f, kOneMinusEps};
  for (const Bsdf& b : sweep_bsdfs())
    for (Vec3 wo : dirs) {
      SCOPED_TRACE("kind " + std::to_string(int(b.kind)) + " alpha " + std::to_string(b.alpha) +
                   " wo.z " + std::to_string(wo.z));
      ASSERT_TRUE(finite_non_negative(b.albedo_hint(wo)));
      std::vector<Vec3> wis = dirs;
      wis.insert(wis.end(), {wo, -wo, Vec3(-wo.x, -wo.y, wo.z), Vec3(0, 0, 1)});
      for (Vec3 wi : wis) {
        Color f = b.eval(wo, wi);
        float p = b.pdf(wo, wi);
        ASSERT_TRUE(finite_non_negative(f)) << "wi.z " << wi.z;
        ASSERT_TRUE(finite_non_negative(p)) << "wi.z " << wi.z;
        if (!is_black(f)) {
          ASSERT_GT(p, 0) << "wi.z " << wi.z;
        }
      }
      for (float ul : us)
        for (float ux : us)
          for (float uy : us)
            for (Transport mode : {Transport::Radiance, Transport::Importance}) {
              std::optional<BsdfSample> s = b.sample(wo, ul, {ux, uy}, mode);
              if (!s) continue;
              ASSERT_TRUE(finite_non_negative(s->weight));
              ASSERT_TRUE(std::isfinite(s->pdf));
              ASSERT_GT(s->pdf, 0);
              ASSERT_NEAR(length(s->wi), 1, 1e-5f);
              if (!s->delta) {
                ASSERT_GT(s->wi.z * (wo.z < 0 ? -1 : 1), 0);
              }
            }
    }
}

}  // namespace
}  // namespace caustic
