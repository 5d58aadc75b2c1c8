// Lights: reported power against an independent Monte Carlo integral of the emission, and
// next-event estimation (sample_li) against emission (sample_le) at a test point: both must
// give the same irradiance. z-tests at alpha = 1e-3 each, fixed seeds.
#include <gtest/gtest.h>

#include <array>

#include "core/rng.h"
#include "core/scene.h"
#include "core/warp.h"
#include "scene_builder.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr double kAlpha = 1e-3;

SceneData base_scene() {
  SceneData s;
  s.source = "test";
  s.materials.push_back(test::lambert(Color(0.5f)));
  s.materials.push_back(test::lambert(Color(0.0f), Color(2.0f, 1.0f, 0.5f)));
  // A floor far below so that the bounds are meaningful.
  test::add_quad(s, {-2, -1, -2}, {0, 0, 4}, {4, 0, 0}, 0);
  s.cameras.push_back(test::camera_at({0, 0, 3}, {0, 0, 0}));
  return s;
}

/// z statistic of a Monte Carlo mean against a value.
double z_of(const std::vector<double>& v, double expected) {
  test::MeanVar m = test::mean_var(v);
  return (m.mean - expected) / std::max(m.standard_error(), 1e-300);
}

TEST(Lights, AreaPowerMatchesEmissionIntegral) {
  SceneData s = base_scene();
  test::add_quad(s, {-0.3f, 1, -0.2f}, {0.6f, 0, 0}, {0, 0, 0.4f}, 1);  // normal -y, 0.24 m^2
  Scene scene(s);
  ASSERT_EQ(scene.lights().lights().size(), 2u);
  Color power = scene.lights().total_power();
  // Independent integral: uniform points on the quad, uniform hemisphere directions.
  Pcg32 rng(7);
  std::vector<double> est;
  const double area = 0.24;
  for (int i = 0; i < 200000; ++i) {
    Vec3 w = warp::uniform_hemisphere(rng.next_2d());
    est.push_back(2.0 * area * w.z / warp::uniform_hemisphere_pdf(w));  // Le = 2 in red
  }
  EXPECT_GT(test::z_two_sided_p(z_of(est, power.x)), kAlpha) << "power " << power.x;
  EXPECT_NEAR(power.y / power.x, 0.5, 1e-6);
}

TEST(Lights, SpotPowerMatchesIntensityIntegral) {
  SceneData s = base_scene();
  PunctualLight l;
  l.kind = PunctualKind::Spot;
  l.position = {0, 0.5f, 0};
  l.direction = {0, -1, 0};
  l.intensity = Color(3.0f);
  l.inner_cone = 0.3f;
  l.outer_cone = 0.7f;
  s.lights.push_back(l);
  Scene scene(s);
  const Light& light = scene.lights().lights().back();
  Pcg32 rng(11);
  std::vector<double> est;
  for (int i = 0; i < 400000; ++i) {
    Vec3 w = warp::uniform_sphere(rng.next_2d());
    est.push_back(3.0 * LightSet::spot_falloff(light, dot(w, l.direction)) /
                  warp::uniform_sphere_pdf(w));
  }
  EXPECT_GT(test::z_two_sided_p(z_of(est, light.power.x)), kAlpha) << "power " << light.power.x;
}

TEST(Lights, PointPowerIsFourPiIntensity) {
  SceneData s = base_scene();
  PunctualLight l;
  l.position = {0, 0.5f, 0};
  l.intensity = Color(2.0f);
  s.lights.push_back(l);
  Scene scene(s);
  EXPECT_NEAR(scene.lights().lights().back().power.x, 8 * kPi, 1e-4);
}

/// Irradiance at point p with normal n: by light sampling, and by counting emitted flux
/// through a small disc of radius r centred at p.
struct IrradiancePair {
  std::vector<double> nee, emitted;
};

IrradiancePair irradiance_both_ways(const Scene& scene, Vec3 p, Vec3 n, float r, int n_nee,
                                    int n_emit) {
  IrradiancePair out;
  Pcg32 rng(1234);
  for (int i = 0; i < n_nee; ++i) {
    auto ls = scene.lights().sample_li(p, rng.next_2d());
    double v = 0;
    if (ls && ls->pdf > 0) v = ls->li.x * std::max(0.0f, dot(ls->wi, n)) / ls->pdf;
    out.nee.push_back(v);
  }
  const double disc = kPi * r * r;
  for (int i = 0; i < n_emit; ++i) {
    float uc = rng.next_float();
    Vec2 up = rng.next_2d(), ud = rng.next_2d();
    auto e = scene.lights().sample_le(uc, up, ud);
    double v = 0;
    if (e) {
      float denom = dot(e->ray.d, n);
      if (denom < 0) {
        float t = dot(p - e->ray.o, n) / denom;
        if (t > 0 && length(e->ray.o + e->ray.d * t - p) < r) v = e->weight.x / disc;
      }
    }
    out.emitted.push_back(v);
  }
  return out;
}

void expect_consistent(const IrradiancePair& e, const char* what) {
  double p = test::welch_t_test(e.nee, e.emitted);
  test::MeanVar a = test::mean_var(e.nee), b = test::mean_var(e.emitted);
  EXPECT_GT(p, kAlpha) << what << ": NEE " << a.mean << " +- " << a.standard_error()
                       << ", emission " << b.mean << " +- " << b.standard_error();
  EXPECT_GT(b.mean, 0) << what;
}

TEST(Lights, NextEventAndEmissionAgreeForEachKind) {
  const Vec3 p{0.1f, -1, 0.05f}, n{0, 1, 0};
  {
    SceneData s = base_scene();
    test::add_quad(s, {-0.3f, 1, -0.2f}, {0.6f, 0, 0}, {0, 0, 0.4f}, 1);
    Scene scene(s);
    expect_consistent(irradiance_both_ways(scene, p, n, 0.05f, 20000, 4000000), "area");
  }
  {
    SceneData s = base_scene();
    s.materials[1].emission = {};
    PunctualLight l;
    l.position = {0, 0.5f, 0};
    l.intensity = Color(2.0f);
    s.lights.push_back(l);
    Scene scene(s);
    expect_consistent(irradiance_both_ways(scene, p, n, 0.05f, 1000, 4000000), "point");
    l.kind = PunctualKind::Spot;
    l.direction = {0, -1, 0};
    l.inner_cone = 0.02f;
    l.outer_cone = 0.3f;
    s.lights = {l};
    Scene spot(s);
    expect_consistent(irradiance_both_ways(spot, p, n, 0.05f, 1000, 2000000), "spot");
    l.kind = PunctualKind::Directional;
    l.direction = normalize(Vec3(0.3f, -1, 0.1f));
    s.lights = {l};
    Scene dir(s);
    expect_consistent(irradiance_both_ways(dir, p, n, 0.2f, 1000, 2000000), "directional");
  }
  {
    SceneData s = base_scene();
    s.background = Color(0.7f);
    Scene scene(s);
    expect_consistent(irradiance_both_ways(scene, p, n, 0.3f, 20000, 4000000), "environment");
  }
}

TEST(Lights, ZeroPowerSceneHasNoLights) {
  SceneData s = base_scene();
  Scene scene(s);
  EXPECT_TRUE(scene.lights().empty());
  EXPECT_FALSE(scene.lights().sample_li({0, 0, 0}, {0.5f, 0.5f}).has_value());
  EXPECT_FALSE(scene.lights().sample_le(0.5f, {0.5f, 0.5f}, {0.5f, 0.5f}).has_value());
}

// ---- AliasTable (light choice in next-event estimation) --------------------------------

std::vector<double> awkward_weights() {
  // Zeros (also first and last), a NaN and a negative (both count as zero), a tiny weight,
  // a dominant one, and many alike.
  std::vector<double> w = {0, 3, 1e-6, 0, std::nan(""), 250, -4, 1, 1, 1, 1, 1, 0.5, 7, 0};
  for (int i = 0; i < 40; ++i) w.push_back(0.1 * (i % 7 + 1));
  w.push_back(0);
  return w;
}

TEST(AliasTable, PicksEachItemWithItsProbabilityExactly) {
  // Deterministic: u on a fine regular grid hits each bin's two parts in proportion to their
  // lengths, so the frequencies equal the probabilities up to the grid's resolution (one
  // grid step per part, 2 n / M in all).
  const std::vector<double> w = awkward_weights();
  AliasTable table(w);
  Distribution1D cdf(w);
  ASSERT_EQ(table.size(), w.size());
  const uint32_t m = 1u << 22;
  std::vector<double> count(w.size(), 0.0);
  for (uint32_t k = 0; k < m; ++k) {
    auto pick = table.sample((k + 0.5f) / m);
    ASSERT_LT(pick.index, w.size());
    EXPECT_EQ(pick.pmf, cdf.pmf(pick.index)) << pick.index;
    count[pick.index] += 1;
  }
  for (size_t i = 0; i < w.size(); ++i) {
    if (cdf.pmf(i) == 0) {
      EXPECT_EQ(count[i], 0) << "zero-weight item " << i << " picked";
      continue;
    }
    EXPECT_NEAR(count[i] / m, cdf.pmf(i), 2.0 * w.size() / m) << "item " << i;
  }
}

TEST(AliasTable, ReusedNumberIsUniformWithinEachPick) {
  // sample_reuse picks what sample picks, and the rest of u is uniform on [0, 1) given the
  // pick. Deterministic: u on a fine regular grid; each item is made of whole bin parts,
  // each of which maps its share of the grid onto [0, 1) evenly, so each item's histogram of
  // reused numbers (16 bins) is flat up to a few grid steps per part. A remainder not
  // rescaled (left in [0, q)) or rescaled by the wrong part empties bins by far.
  const std::vector<double> w = awkward_weights();
  AliasTable table(w);
  const uint32_t m = 1u << 22;
  constexpr int kBins = 16;
  std::vector<std::array<double, kBins>> hist(w.size());
  for (auto& h : hist) h.fill(0);
  for (uint32_t k = 0; k < m; ++k) {
    const float u = (k + 0.5f) / m;
    const AliasTable::Reused r = table.sample_reuse(u);
    ASSERT_EQ(r.pick.index, table.sample(u).index);
    ASSERT_GE(r.u, 0.0f);
    ASSERT_LT(r.u, 1.0f);
    hist[r.pick.index][static_cast<int>(r.u * kBins)] += 1;
  }
  for (size_t i = 0; i < w.size(); ++i) {
    double total = 0;
    for (double c : hist[i]) total += c;
    if (total < 1000 * kBins) continue;  // too few grid points for a flat histogram
    for (int b = 0; b < kBins; ++b)
      EXPECT_NEAR(hist[i][b], total / kBins, 0.01 * total / kBins + 2.0 * w.size())
          << "item " << i << " bin " << b;
  }
}

TEST(AliasTable, RandomPicksFitTheWeights) {
  // Chi-square goodness of fit at alpha = 1e-3 (pooling expected counts below 5), 1M
  // independent uniforms, fixed seed.
  const std::vector<double> w = awkward_weights();
  AliasTable table(w);
  Distribution1D cdf(w);
  Pcg32 rng(17);
  const int n = 1000000;
  std::vector<double> observed(w.size(), 0.0), expected(w.size());
  for (int k = 0; k < n; ++k) observed[table.sample(rng.next_float()).index] += 1;
  for (size_t i = 0; i < w.size(); ++i) expected[i] = cdf.pmf(i) * static_cast<double>(n);
  auto r = test::chi_square(observed, expected);
  EXPECT_GT(r.p_value, kAlpha) << r.message << " chi2 " << r.statistic << " dof " << r.dof;
}

TEST(AliasTable, DegenerateWeights) {
  EXPECT_TRUE(AliasTable(std::vector<double>{}).empty());
  EXPECT_TRUE(AliasTable(std::vector<double>{0, 0, -1}).empty());
  AliasTable one(std::vector<double>{0, 0, 5, 0});
  for (float u : {0.0f, 0.3f, 0.6f, 0x1.fffffep-1f}) {
    EXPECT_EQ(one.sample(u).index, 2u) << u;
    EXPECT_EQ(one.sample(u).pmf, 1.0f) << u;
  }
}

}  // namespace
}  // namespace caustic
