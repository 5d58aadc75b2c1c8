// The photon shooting pass (photon/shoot.h) against exact answers:
// - energy: in closed scenes every emitted photon hits, so the kDirect photons carry exactly
//   the lights' power; with Russian roulette the power stored at bounce k of the albedo-a
//   furnace is Phi a^(k-1) (z-tests, Sidak over the family, alpha = 0.01); Fractional
//   termination falls short of the series by exactly the truncated tail (its bias);
// - classification: no caustic photons without S surfaces; a glass sphere's caustic lands
//   in the regions derived from the sphere's exact geometry; shadow photons lie in the
//   geometric shadow of an occluder and lit photons outside it;
// - determinism across thread counts and seeds; the hard cases (no light, a light seeing
//   nothing, albedo 0.99, NaN materials) end, stay finite and explain themselves.
// Every statistical test uses fixed seeds (deterministic outcome) and states its level.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>

#include "photon/shoot.h"
#include "render_util.h"
#include "scene_builder.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr double kAlpha = 0.01;

// ---- Scenes in code ---------------------------------------------------------------------

/// Axis-aligned box of six quads, normals outward (or inward for a closed room).
void add_box(SceneData& s, Vec3 lo, Vec3 hi, uint32_t m, bool inward = false) {
  Vec3 d = hi - lo;
  auto quad = [&](Vec3 p, Vec3 a, Vec3 b) {
    if (inward) std::swap(a, b);
    test::add_quad(s, p, a, b, m);
  };
  quad(lo, {d.x, 0, 0}, {0, 0, d.z});                  // -y
  quad({lo.x, hi.y, lo.z}, {0, 0, d.z}, {d.x, 0, 0});  // +y
  quad(lo, {0, 0, d.z}, {0, d.y, 0});                  // -x
  quad({hi.x, lo.y, lo.z}, {0, d.y, 0}, {0, 0, d.z});  // +x
  quad(lo, {0, d.y, 0}, {d.x, 0, 0});                  // -z
  quad({lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0});  // +z
}

/// UV sphere with smooth shading normals, counter-clockwise seen from outside (the index
/// pattern of scenes/make_scenes.py).
void add_sphere(SceneData& s, Vec3 c, float r, int segments, int rings, uint32_t m) {
  uint32_t base = static_cast<uint32_t>(s.positions.size());
  std::vector<Vec3> pts{{0, 1, 0}};
  for (int i = 1; i < rings; ++i) {
    double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      double ph = 2 * M_PI * j / segments;
      pts.push_back(Vec3(float(std::sin(th) * std::cos(ph)), float(std::cos(th)),
                         float(-std::sin(th) * std::sin(ph))));
    }
  }
  uint32_t bottom = static_cast<uint32_t>(pts.size());
  pts.push_back({0, -1, 0});
  for (Vec3 p : pts) {
    s.positions.push_back(c + p * r);
    s.normals.push_back(p);
    s.uvs.push_back({});
  }
  auto ring = [&](int i, int j) {
    return static_cast<uint32_t>(1 + (i - 1) * segments + j % segments);
  };
  auto tri = [&](uint32_t a, uint32_t b, uint32_t d) {
    s.triangles.push_back({{base + a, base + b, base + d}, m, true, false});
  };
  for (int j = 0; j < segments; ++j) {
    tri(0, ring(1, j), ring(1, j + 1));
    tri(bottom, ring(rings - 1, j + 1), ring(rings - 1, j));
    for (int i = 1; i < rings - 1; ++i) {
      uint32_t a = ring(i, j), b = ring(i, j + 1), cc = ring(i + 1, j), dd = ring(i + 1, j + 1);
      tri(a, cc, dd);
      tri(a, dd, b);
    }
  }
}

Material dielectric(float ior) {
  Material m;
  m.kind = MaterialKind::Dielectric;
  m.base_color = Color(1.0f);
  m.ior = ior;
  return m;
}

SceneData empty_scene() {
  SceneData s;
  s.source = "test";
  s.cameras.push_back(test::camera_at({0, 1, 4}, {0, 0, 0}));
  return s;
}

/// Closed furnace box [-1,1]^3: every wall emits `le` inward and reflects with `albedo`.
SceneData furnace_box(float albedo, Color le = Color(1.0f)) {
  SceneData s = empty_scene();
  s.materials.push_back(test::lambert(Color(albedo), le));
  add_box(s, {-1, -1, -1}, {1, 1, 1}, 0, true);
  return s;
}

std::unique_ptr<Scene> load_scene(const std::string& name) {
  return std::make_unique<Scene>(load_gltf(test::scene_path(name)));
}

// ---- Helpers ----------------------------------------------------------------------------

std::array<double, 3> total_power(const std::vector<Photon>& v, uint8_t need = 0,
                                  uint8_t reject = 0) {
  std::array<double, 3> t{0, 0, 0};
  for (const Photon& p : v)
    if ((p.flags & need) == need && !(p.flags & reject))
      for (int c = 0; c < 3; ++c) t[c] += p.power[c];
  return t;
}

/// Total power averaged over the channels.
double mean_power(const std::vector<Photon>& v) {
  auto t = total_power(v);
  return (t[0] + t[1] + t[2]) / 3;
}

/// Bounce index (1 = first hit) of each photon of a global map in a closed all-D scene: paths
/// are stored in order and every path starts with its kDirect photon.
std::vector<int> bounce_indices(const std::vector<Photon>& v) {
  std::vector<int> k(v.size());
  int cur = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    cur = (v[i].flags & photon_flags::kDirect) ? 1 : cur + 1;
    k[i] = cur;
  }
  return k;
}

bool all_finite(const PhotonSet& s) {
  for (const Photon& p : s.photons)
    if (!is_finite(p.power) || min_component(p.power) < 0 || !is_finite(p.position)) return false;
  return true;
}

ShootOptions quiet_options() {
  ShootOptions o;
  o.quiet = true;
  return o;
}

// ---- Energy -----------------------------------------------------------------------------

// The kDirect photons of a closed scene carry exactly the emitted power: every emitted
// photon hits a wall (count check), and each carries weight / N. In the furnace all emitters
// have one radiance, so each weight equals Phi and the sum is Phi up to float rounding
// (tolerance 1e-5 relative, per channel). Fails for a wrong pmf, area or 1/N.
TEST(PhotonEnergy, DirectPowerEqualsLightPowerInFurnace) {
  auto scene = load_scene("furnace-0.5");
  ShootOptions o = quiet_options();
  o.global_photons = 100000;
  ShootResult r = shoot_photons(*scene, o);
  ASSERT_GE(r.global.photons.size(), o.global_photons);
  EXPECT_TRUE(r.global.note.empty()) << r.global.note;
  size_t direct = 0;
  for (const Photon& p : r.global.photons) direct += (p.flags & photon_flags::kDirect) != 0;
  EXPECT_EQ(direct, r.global.emitted) << "every photon of a closed scene hits once directly";
  Color phi = scene->lights().total_power();
  auto t = total_power(r.global.photons, photon_flags::kDirect);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[c] / phi[c], 1.0, 1e-5) << "channel " << c;
}

// A closed box with two coloured area lights, a point light and a spot light inside: the
// light choice is by (average) power, so per channel the photons' weights differ, and the
// kDirect sum equals Phi per channel only if choice pmf, per-light power and 1/N agree. The
// error left is the light-choice stratification of the Sobol sequence, O(log N / N): the
// tolerance is 2e-3 relative (independent sampling would show ~1e-2 noise here; a missing
// pmf or a wrong cone solid angle is off by far more).
TEST(PhotonEnergy, DirectPowerEqualsLightPowerWithSeveralLights) {
  SceneData s = empty_scene();
  s.materials.push_back(test::lambert(Color(0.5f)));
  s.materials.push_back(test::lambert(Color(0.3f), Color(4.0f, 3.0f, 2.0f)));
  s.materials.push_back(test::lambert(Color(0.3f), Color(0.5f, 1.0f, 3.0f)));
  add_box(s, {-1, -1, -1}, {1, 1, 1}, 0, true);
  test::add_quad(s, {-0.2f, 0.98f, -0.2f}, {0.4f, 0, 0}, {0, 0, 0.4f}, 1);   // faces -y
  test::add_quad(s, {-0.98f, -0.3f, -0.3f}, {0, 0.6f, 0}, {0, 0, 0.6f}, 2);  // faces +x
  PunctualLight point;
  point.kind = PunctualKind::Point;
  point.position = {0.3f, -0.2f, 0.1f};
  point.intensity = {1.0f, 2.0f, 0.5f};
  PunctualLight spot;
  spot.kind = PunctualKind::Spot;
  spot.position = {0, 0, 0.5f};
  spot.direction = {0, 0, -1};
  spot.intensity = {0.5f, 0.5f, 2.0f};
  spot.inner_cone = 0.3f;
  spot.outer_cone = 0.6f;
  s.lights = {point, spot};
  Scene scene(std::move(s));
  ASSERT_EQ(scene.lights().lights().size(), 6u);  // 4 emitting triangles + 2 punctual
  ShootOptions o = quiet_options();
  o.global_photons = 200000;
  ShootResult r = shoot_photons(scene, o);
  size_t direct = 0;
  for (const Photon& p : r.global.photons) direct += (p.flags & photon_flags::kDirect) != 0;
  EXPECT_EQ(direct, r.global.emitted);
  Color phi = scene.lights().total_power();
  auto t = total_power(r.global.photons, photon_flags::kDirect);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[c] / phi[c], 1.0, 2e-3) << "channel " << c;
}

// Russian roulette in the albedo-0.5 furnace: every path survives each bounce with q = 0.5
// and the power stays Phi/N, so the power stored at bounce k is (Phi/N) Binomial(N, a^(k-1))
// with mean Phi a^(k-1). With a fixed N (the emission cap) and the independent sampler the
// binomial variance is exact; the Sobol run is tested with the same (conservative) variance.
// k = 1 is exact (checked above); k = 2..6 for two samplers: 10 z-tests, Sidak-corrected to
// family alpha = 0.01. Resolves a 3% error at k = 6; not dividing by q fails by factors.
TEST(PhotonEnergy, RussianRoulettePerBounceMatchesGeometricSeries) {
  auto scene = load_scene("furnace-0.5");
  const double phi = average(scene->lights().total_power());
  const double a = 0.5;
  const uint64_t n = 120000;
  const int kMax = 6;
  const double alpha = test::sidak(kAlpha, 2 * (kMax - 1));
  for (SamplerKind kind : {SamplerKind::Independent, SamplerKind::Sobol}) {
    ShootOptions o = quiet_options();
    o.sampler = kind;
    o.seed = 5;
    o.global_photons = 100 * n;  // never reached: exactly n paths are emitted
    o.max_emitted = n;
    ShootResult r = shoot_photons(*scene, o);
    ASSERT_EQ(r.global.emitted, n);
    std::vector<int> k = bounce_indices(r.global.photons);
    std::vector<double> per(kMax + 1, 0.0);
    float pmin = kInf, pmax = 0;
    for (size_t i = 0; i < k.size(); ++i) {
      if (k[i] <= kMax) per[k[i]] += average(r.global.photons[i].power);
      pmin = std::min(pmin, average(r.global.photons[i].power));
      pmax = std::max(pmax, average(r.global.photons[i].power));
    }
    // (up to the float rounding of the per-triangle emission weights)
    EXPECT_NEAR(pmax / pmin, 1.0, 1e-5)
        << "RR on a grey surface keeps every photon's power at Phi/N";
    EXPECT_NEAR(per[1] / phi, 1.0, 1e-5);
    for (int b = 2; b <= kMax; ++b) {
      double p = std::pow(a, b - 1);
      double expected = phi * p;
      double sd = phi / n * std::sqrt(n * p * (1 - p));
      double z = (per[b] - expected) / sd;
      EXPECT_GT(test::z_two_sided_p(z), alpha)
          << sampler_kind_name(kind) << " bounce " << b << ": stored " << per[b] << ", expected "
          << expected << " (z = " << z << ")";
    }
  }
}

// Fractional termination is biased: in the furnace (a = 0.5, threshold 0.01) a path stops
// once its power falls below 1% of the emitted power, i.e. after the 7th hit (0.5^7 < 0.01 <=
// 0.5^6), so the stored power is exactly Phi (1 + ... + 0.5^6) = 1.984375 Phi instead of the
// unbiased 2 Phi: short by 0.78%, far beyond float rounding (checked to 1e-5). Every path has
// exactly 7 photons. Russian roulette on the same scene is within its 3-sigma band of 2 Phi.
TEST(PhotonEnergy, FractionalTerminationFallsShort) {
  auto scene = load_scene("furnace-0.5");
  const double phi = average(scene->lights().total_power());
  ShootOptions o = quiet_options();
  o.global_photons = 140000;
  o.termination = Termination::Fractional;
  ShootResult f = shoot_photons(*scene, o);
  auto t = total_power(f.global.photons);
  double truncated = (1 - std::pow(0.5, 7)) / (1 - 0.5);
  EXPECT_NEAR(t[0] / phi, truncated, 1e-5);
  EXPECT_LT(t[0] / phi, 2.0 * (1 - 0.005)) << "the bias must be measurable";
  EXPECT_EQ(f.global.photons.size(), 7 * f.global.emitted);

  o.termination = Termination::RussianRoulette;
  o.global_photons = 600000;
  ShootResult rr = shoot_photons(*scene, o);
  double total = total_power(rr.global.photons)[0] / phi;
  // Photons per path ~ geometric with mean 2 and variance 2.
  double se = std::sqrt(2.0 / rr.global.emitted);
  EXPECT_LT(std::fabs(total - 2.0), 3 * se) << "RR total " << total;
  EXPECT_GT(2.0 - t[0] / phi, 3 * se) << "fractional's shortfall exceeds RR's noise";
}

// Every sampler drives emission and scattering: direct power is exact in the furnace for
// all of them (all emitters have the same weight), and the total stored power matches 2 Phi
// (z-test, per-path variance 2, Sidak over the 5 samplers at alpha = 0.01).
TEST(PhotonEnergy, EverySamplerIsUnbiased) {
  auto scene = load_scene("furnace-0.5");
  const double phi = average(scene->lights().total_power());
  const std::array<SamplerKind, 5> kinds = {SamplerKind::Independent, SamplerKind::Stratified,
                                            SamplerKind::Halton, SamplerKind::Hammersley,
                                            SamplerKind::Sobol};
  const double alpha = test::sidak(kAlpha, static_cast<int>(kinds.size()));
  for (SamplerKind kind : kinds) {
    ShootOptions o = quiet_options();
    o.sampler = kind;
    o.seed = 3;
    o.global_photons = 60000;
    ShootResult r = shoot_photons(*scene, o);
    EXPECT_NEAR(total_power(r.global.photons, photon_flags::kDirect)[1] / phi, 1.0, 1e-5)
        << sampler_kind_name(kind);
    double total = total_power(r.global.photons)[1] / phi;
    double z = (total - 2.0) / std::sqrt(2.0 / r.global.emitted);
    EXPECT_GT(test::z_two_sided_p(z), alpha) << sampler_kind_name(kind) << ": total " << total;
    EXPECT_TRUE(all_finite(r.global));
  }
}

// ---- Classification ---------------------------------------------------------------------

// Without S surfaces there is no L S+ D path: the caustic map of cornell-diffuse is empty,
// the pass stops (it does not spend 64 x target emissions) and says why; no global photon
// is flagged caustic either.
TEST(PhotonClasses, NoCausticsWithoutSpecularSurfaces) {
  auto scene = load_scene("cornell-diffuse");
  ShootOptions o = quiet_options();
  o.caustic_photons = 10000;
  o.global_photons = 20000;
  ShootResult r = shoot_photons(*scene, o);
  EXPECT_TRUE(r.caustic.photons.empty());
  EXPECT_NE(r.caustic.note.find("caustic map"), std::string::npos) << r.caustic.note;
  EXPECT_GT(r.caustic.emitted, 0u);
  EXPECT_LT(r.caustic.emitted, 64 * o.caustic_photons) << "a starved map stops early";
  for (const Photon& p : r.global.photons) EXPECT_EQ(p.flags & photon_flags::kCaustic, 0);
  EXPECT_TRUE(r.global.note.empty());
}

/// Exact caustic of an ideal glass sphere (centre height c, radius r, index n) over the floor
/// y = 0, lit by a point source at height h on the axis through rays within `alpha_max` of
/// the axis: rays are meridional, so a 2D trace of every reflect/refract branch gives, per
/// number of specular bounces k, the largest distance from the axis at which a path reaches
/// the floor (entries absent: no such path reaches the floor).
std::map<int, double> sphere_caustic_radii(double r, double c, double h, double n, double alpha_max,
                                           int max_k) {
  std::map<int, double> out;
  struct State {
    double ox, oy, dx, dy;
    int k;
    bool inside;
  };
  for (int s = 0; s <= 4000; ++s) {
    double a = alpha_max * s / 4000;
    std::vector<State> stack{{0, h, std::sin(a), -std::cos(a), 0, false}};
    while (!stack.empty()) {
      State st = stack.back();
      stack.pop_back();
      double ox = st.ox, oy = st.oy - c;
      double b = ox * st.dx + oy * st.dy, q = ox * ox + oy * oy - r * r, disc = b * b - q;
      double t = -1;
      if (disc >= 0) {
        double sq = std::sqrt(disc);
        for (double tt : {-b - sq, -b + sq})
          if (tt > 1e-9) {
            t = tt;
            break;
          }
      }
      if (t < 0) {
        if (st.k >= 1 && st.dy < 0) {
          double x = std::fabs(st.ox - st.oy / st.dy * st.dx);
          out[st.k] = std::max(out[st.k], x);
        }
        continue;
      }
      if (st.k + 1 > max_k) continue;
      double px = st.ox + t * st.dx, py = st.oy + t * st.dy;
      double nx = px / r, ny = (py - c) / r;
      if (st.inside) nx = -nx, ny = -ny;  // the normal on the arriving side
      double cosi = -(st.dx * nx + st.dy * ny);
      double eta = st.inside ? n : 1 / n;
      stack.push_back({px, py, st.dx + 2 * cosi * nx, st.dy + 2 * cosi * ny, st.k + 1, st.inside});
      double k2 = 1 - eta * eta * (1 - cosi * cosi);
      if (k2 >= 0) {
        double ct = std::sqrt(k2);
        stack.push_back({px, py, eta * st.dx + (eta * cosi - ct) * nx,
                         eta * st.dy + (eta * cosi - ct) * ny, st.k + 1, !st.inside});
      }
    }
  }
  return out;
}

// Glass sphere (r = 0.5, centre 1 m above a Lambertian floor, ior 1.5) under a spot light
// 2 m above its centre whose cone (half-angle asin(0.075) = 4.3 deg) only meets the sphere at
// incidence sin i <= 0.3. Derived from the geometry (sphere_caustic_radii, exact sphere):
// outer reflections (k = 1) go upward and escape (reflected direction within alpha + 2i <
// 90 deg of vertical); k = 3 and 5 (odd internal reflections) leave through the top, upward;
// k = 2 (in, out) lands within 0.019 m of the axis (the focal spot: the floor lies near the
// focus); k = 4 within 0.99 m. Tolerance 5 mm for the 128 x 64 tessellation (chord
// deviation 0.6 mm, interpolated normals; the measured k = 2 spot is 18.9 mm against the
// exact 18.9 mm). Paths with k >= 6 carry Fresnel R^4 ~ 3e-6 of the
// photons and may land anywhere on the floor. So: every caustic photon lies on the floor,
// has k >= 2, k = 2 photons are in the focal disc, k = 4 in the 0.99 m disc, no odd k < 7,
// and (Fresnel R ~ 4%) at least 98% of them have k = 2.
TEST(PhotonClasses, GlassSphereCausticLandsInTheDerivedRegion) {
  const float r = 0.5f, c = 1.0f, h = 3.0f, ior = 1.5f;
  const double alpha_max = std::asin(0.3 * r / (h - c));
  SceneData s = empty_scene();
  s.materials.push_back(test::lambert(Color(0.8f)));
  s.materials.push_back(dielectric(ior));
  test::add_quad(s, {-3, 0, -3}, {0, 0, 6}, {6, 0, 0}, 0);
  add_sphere(s, {0, c, 0}, r, 128, 64, 1);
  PunctualLight spot;
  spot.kind = PunctualKind::Spot;
  spot.position = {0, h, 0};
  spot.direction = {0, -1, 0};
  spot.intensity = Color(10.0f);
  spot.inner_cone = spot.outer_cone = static_cast<float>(alpha_max);
  s.lights = {spot};
  Scene scene(std::move(s));
  for (const TriangleData& t : scene.triangles())
    if (t.material == 1) {
      ASSERT_GT(dot(t.ng, t.p0 + (t.e1 + t.e2) / 3 - Vec3(0, c, 0)), 0) << "sphere winding";
    }

  auto radii = sphere_caustic_radii(r, c, h, ior, alpha_max, 6);
  ASSERT_TRUE(radii.count(2) && radii.count(4));
  for (int k : {1, 3, 5})
    ASSERT_EQ(radii.count(k), 0u) << "k = " << k << " reaches the floor in the exact trace";
  const double tol = 0.005, r2 = radii[2] + tol, r4 = radii[4] + tol;
  EXPECT_LT(radii[2], 0.03);  // the stated focal spot
  EXPECT_NEAR(radii[4], 0.99, 0.01);

  ShootOptions o = quiet_options();
  o.caustic_photons = 40000;
  ShootResult res = shoot_photons(scene, o);
  ASSERT_GE(res.caustic.photons.size(), o.caustic_photons);
  std::map<int, size_t> by_k;
  for (const Photon& p : res.caustic.photons) {
    ASSERT_NEAR(p.position.y, 0.0f, 1e-4f)
        << "caustic photons lie on the floor (the only D surface)";
    EXPECT_EQ(p.flags, photon_flags::kCaustic);
    double rho = std::hypot(p.position.x, p.position.z);
    int k = p.specular_bounces;
    ++by_k[k];
    ASSERT_GE(k, 2) << "a caustic through the sphere has at least two specular bounces";
    if (k == 2) {
      ASSERT_LE(rho, r2) << "k = 2 photon outside the focal disc";
    }
    if (k == 4) {
      ASSERT_LE(rho, r4) << "k = 4 photon outside its disc";
    }
    if (k < 7) {
      ASSERT_EQ(k % 2, 0) << "odd k < 7 leaves the sphere upward";
    }
  }
  EXPECT_GE(by_k[2], 0.98 * res.caustic.photons.size());
  EXPECT_GT(by_k[4], 0u);
  // Power: the caustic carries (1 - R)^2 of the spot's power per k = 2 path, R <= 4.6% at
  // sin i <= 0.3: between 0.9 and 1 of Phi in total.
  double phi = average(scene.lights().total_power());
  double t = mean_power(res.caustic.photons);
  EXPECT_GT(t / phi, 0.9);
  EXPECT_LT(t / phi, 1.0);
}

/// True when the segment from p to q meets the box [lo, hi] (slab test).
bool segment_hits_box(Vec3 p, Vec3 q, Vec3 lo, Vec3 hi) {
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 3; ++i) {
    double d = q[i] - p[i];
    if (std::fabs(d) < 1e-12) {
      if (p[i] < lo[i] || p[i] > hi[i]) return false;
      continue;
    }
    double a = (lo[i] - p[i]) / d, b = (hi[i] - p[i]) / d;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// Shadow photons (Jensen 1995) behind an opaque box over a floor, point light above: the box
// [-0.5,0.5] x [0.8,1.2] x [-0.4,0.4], light at (0.3, 3, 0.2) (inside the box's footprint,
// so the top face is its only front face). On the floor, a point is in the geometric shadow
// iff its segment to the light meets the box (the projection through the box's silhouette
// edges); a point light has no penumbra, and the boundary tolerance is eps = 1e-3 m (ray
// offsets are ~1e-6 m): every floor kShadow photon is in the shadow of the box grown by eps,
// every floor kLit photon outside the shadow of the box shrunk by eps. Shadow photons on the
// box itself are on its back faces (bottom, sides), lit ones on the top. Each shadow photon
// follows its ray's lit photon with the same power.
TEST(PhotonClasses, ShadowPhotonsOnlyBehindOccluders) {
  const Vec3 lo(-0.5f, 0.8f, -0.4f), hi(0.5f, 1.2f, 0.4f), light(0.3f, 3, 0.2f);
  SceneData s = empty_scene();
  s.materials.push_back(test::lambert(Color(0.8f)));
  test::add_quad(s, {-3, 0, -3}, {0, 0, 6}, {6, 0, 0}, 0);
  add_box(s, lo, hi, 0);
  PunctualLight pl;
  pl.kind = PunctualKind::Point;
  pl.position = light;
  pl.intensity = Color(5.0f);
  s.lights = {pl};
  Scene scene(std::move(s));
  ShootOptions o = quiet_options();
  o.shadow_photons = 60000;
  ShootResult r = shoot_photons(scene, o);
  ASSERT_GE(r.shadow.photons.size(), o.shadow_photons);
  const float eps = 1e-3f;
  const Vec3 grow(eps);
  size_t floor_shadow = 0, box_shadow = 0, floor_lit = 0, box_lit = 0;
  Color last_lit(-1.0f);
  for (const Photon& p : r.shadow.photons) {
    const bool lit = p.flags == photon_flags::kLit, shadow = p.flags == photon_flags::kShadow;
    ASSERT_TRUE(lit || shadow) << "flags " << int(p.flags);
    const bool on_floor = std::fabs(p.position.y) < 1e-4f;
    bool on_box = false;
    Vec3 q = p.position;
    bool inside_grown = q.x > lo.x - 1e-4f && q.x < hi.x + 1e-4f && q.y > lo.y - 1e-4f &&
                        q.y < hi.y + 1e-4f && q.z > lo.z - 1e-4f && q.z < hi.z + 1e-4f;
    if (inside_grown && !on_floor) on_box = true;
    ASSERT_TRUE(on_floor || on_box) << "photon off every surface";
    if (lit) {
      last_lit = p.power;
      if (on_floor) {
        ++floor_lit;
        EXPECT_FALSE(segment_hits_box(q, light, lo + grow, hi - grow))
            << "lit photon in the shadow at " << q.x << "," << q.z;
      } else {
        ++box_lit;
        EXPECT_NEAR(q.y, hi.y, 1e-4f) << "lit photon on a back face of the box";
      }
    } else {
      EXPECT_EQ(p.power, last_lit) << "a shadow photon carries its ray's power";
      if (on_floor) {
        ++floor_shadow;
        EXPECT_TRUE(segment_hits_box(q, light, lo - grow, hi + grow))
            << "shadow photon outside the shadow at " << q.x << "," << q.z;
      } else {
        ++box_shadow;
        // Back faces: the bottom face and the four sides (light inside the footprint).
        bool top = std::fabs(q.y - hi.y) < 1e-4f && q.x > lo.x + 1e-4f && q.x < hi.x - 1e-4f &&
                   q.z > lo.z + 1e-4f && q.z < hi.z - 1e-4f;
        EXPECT_FALSE(top) << "shadow photon on the box's lit face";
      }
    }
  }
  EXPECT_GT(floor_shadow, 100u);
  EXPECT_GT(box_shadow, 100u);
  EXPECT_GT(floor_lit, 100u);
  EXPECT_GT(box_lit, 100u);
  // Rays through the box cross exactly one back face of it before the floor (or escape):
  // every box shadow photon precedes at most one floor shadow photon.
  EXPECT_LE(floor_shadow, box_shadow);
}

// ---- Determinism ------------------------------------------------------------------------

// The same seed gives bit-identical photon arrays (and emitted counts) at 1 and 2 threads, for
// all three maps of the default scene; another seed gives different photons.
TEST(PhotonDeterminism, ThreadCountAndSeed) {
  auto scene = load_scene("cornell-box");
  ShootOptions o = quiet_options();
  o.global_photons = 30000;
  o.caustic_photons = 5000;
  o.shadow_photons = 20000;
  o.seed = 11;
  auto run = [&](int threads, uint64_t seed) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    ShootOptions oo = o;
    oo.seed = seed;
    return shoot_photons(*scene, oo);
  };
  ShootResult a = run(1, 11), b = run(2, 11), d = run(2, 12);
  auto same = [](const PhotonSet& x, const PhotonSet& y) {
    return x.emitted == y.emitted && x.photons.size() == y.photons.size() &&
           std::memcmp(x.photons.data(), y.photons.data(), x.photons.size() * sizeof(Photon)) == 0;
  };
  EXPECT_TRUE(same(a.global, b.global));
  EXPECT_TRUE(same(a.caustic, b.caustic));
  EXPECT_TRUE(same(a.shadow, b.shadow));
  EXPECT_FALSE(same(a.global, d.global));
  EXPECT_FALSE(same(a.caustic, d.caustic));
  EXPECT_FALSE(same(a.shadow, d.shadow));
  // The default scene has both caustic kinds: via the mirror (k = 1) and the glass (k >= 2).
  size_t k1 = 0, k2 = 0;
  for (const Photon& p : a.caustic.photons) (p.specular_bounces == 1 ? k1 : k2) += 1;
  EXPECT_GT(k1, 0u);
  EXPECT_GT(k2, 0u);
  // The maps use separate emission sequences: with a shared one, the shadow map's lit photons
  // and the global map's direct photons would coincide bit for bit (same first hits).
  std::vector<std::array<float, 3>> lit, direct;
  for (const Photon& p : a.shadow.photons)
    if (p.flags & photon_flags::kLit) lit.push_back({p.position.x, p.position.y, p.position.z});
  for (const Photon& p : a.global.photons)
    if (p.flags & photon_flags::kDirect)
      direct.push_back({p.position.x, p.position.y, p.position.z});
  std::sort(lit.begin(), lit.end());
  size_t shared = 0;
  for (const auto& q : direct) shared += std::binary_search(lit.begin(), lit.end(), q);
  EXPECT_LT(shared, 10u) << "the maps share an emission sequence";
}

// ---- Hard cases -------------------------------------------------------------------------

// No light, or only a zero-power one: every map is empty with a note, nothing is emitted.
TEST(PhotonHardCases, NoLight) {
  for (bool zero_power_light : {false, true}) {
    SceneData s = empty_scene();
    s.materials.push_back(test::lambert(Color(0.5f)));
    test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);
    if (zero_power_light) {
      PunctualLight pl;
      pl.position = {0, 1, 0};
      pl.intensity = Color(0.0f);
      s.lights = {pl};
    }
    Scene scene(std::move(s));
    ShootOptions o = quiet_options();
    o.global_photons = o.caustic_photons = o.shadow_photons = 1000;
    ShootResult r = shoot_photons(scene, o);
    for (const PhotonSet* m : {&r.global, &r.caustic, &r.shadow}) {
      EXPECT_TRUE(m->photons.empty());
      EXPECT_EQ(m->emitted, 0u);
      EXPECT_NE(m->note.find("no light"), std::string::npos) << m->note;
    }
  }
}

// A spot light pointing away from all geometry: every photon escapes. The pass must stop with
// a note instead of emitting 64 x target photons for nothing (or hanging).
TEST(PhotonHardCases, LightThatSeesNothing) {
  SceneData s = empty_scene();
  s.materials.push_back(test::lambert(Color(0.5f)));
  test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);
  PunctualLight spot;
  spot.kind = PunctualKind::Spot;
  spot.position = {0, 1, 0};
  spot.direction = {0, 1, 0};
  spot.intensity = Color(1.0f);
  spot.outer_cone = 0.5f;
  s.lights = {spot};
  Scene scene(std::move(s));
  ShootOptions o = quiet_options();
  o.global_photons = o.caustic_photons = o.shadow_photons = 200000;
  Timer t;
  ShootResult r = shoot_photons(scene, o);
  for (const PhotonSet* m : {&r.global, &r.caustic, &r.shadow}) {
    EXPECT_TRUE(m->photons.empty());
    EXPECT_FALSE(m->note.empty());
    EXPECT_LT(m->emitted, 64 * o.global_photons);
  }
  EXPECT_NE(r.global.note.find("barely reach"), std::string::npos) << r.global.note;
  EXPECT_LT(t.seconds(), 20.0);
}

// Albedo 0.99 furnace box (every wall emits 1 and reflects 0.99): Russian roulette ends the
// paths (mean 100 hits); the stored power matches Phi (1 - a^D) / (1 - a) for D = max_depth
// (z-test, per-path count variance a / (1 - a)^2, alpha = 0.01 per run, three runs); with
// max_depth = 64 no path exceeds 64 photons and many reach exactly 64. All powers finite.
// The first two runs keep every photon (max_stored_per_path 0), so that the paths can be
// told apart by their kDirect photons; the third thins them to 16 per path on average.
TEST(PhotonHardCases, AlbedoNinetyNine) {
  Scene scene(furnace_box(0.99f));
  const double phi = average(scene.lights().total_power()), a = 0.99;
  const double alpha = test::sidak(kAlpha, 3);
  for (int depth : {1024, 64, -1}) {
    ShootOptions o = quiet_options();
    o.global_photons = 1500000;
    o.max_depth = depth > 0 ? depth : 1024;
    o.max_stored_per_path = depth > 0 ? 0 : kStoredPerPath;
    ShootResult r = shoot_photons(scene, o);
    if (depth < 0) {
      // Thinned: each of the N hits of a path stores with probability p, power / p, so a
      // path's total has variance E[N] (1 - p) / p + Var N.
      const double en = (1 - std::pow(a, 1024)) / (1 - a), p = kStoredPerPath / en;
      const double se = std::sqrt((en * (1 - p) / p + a / ((1 - a) * (1 - a))) / r.global.emitted);
      const double total = mean_power(r.global.photons) / phi;
      EXPECT_GT(test::z_two_sided_p((total - en) / se), alpha)
          << "thinned: total " << total << ", expected " << en << " +- " << se;
      EXPECT_GT(r.global.emitted, 1500000 / (2 * kStoredPerPath)) << "thinning emits more paths";
      continue;
    }
    ASSERT_TRUE(all_finite(r.global));
    std::vector<int> k = bounce_indices(r.global.photons);
    int longest = *std::max_element(k.begin(), k.end());
    size_t at_cap = std::count(k.begin(), k.end(), depth);
    EXPECT_LE(longest, depth);
    if (depth == 64) {
      EXPECT_GT(at_cap, r.global.emitted / 4) << "0.99^63 = 53% of paths reach the cap";
    }
    double expected = (1 - std::pow(a, depth)) / (1 - a);
    // Count per path: truncated geometric; its variance is below the untruncated a/(1-a)^2.
    double se = std::sqrt(a / ((1 - a) * (1 - a)) / r.global.emitted);
    double total = mean_power(r.global.photons) / phi;
    EXPECT_GT(test::z_two_sided_p((total - expected) / se), alpha)
        << "max_depth " << depth << ": total " << total << ", expected " << expected << " +- "
        << se;
  }
}

// A material with NaN albedo poisons the paths that reach it: those photons are skipped and
// counted, never stored, and every stored power stays finite.
TEST(PhotonHardCases, NonFinitePowerIsSkipped) {
  SceneData s = furnace_box(0.5f);
  Material bad = test::lambert(Color(std::nanf("")));
  s.materials.push_back(bad);
  test::add_quad(s, {-0.5f, -0.99f, -0.5f}, {0, 0, 1}, {1, 0, 0}, 1);  // faces +y, on the floor
  Scene scene(std::move(s));
  ShootOptions o = quiet_options();
  o.global_photons = 50000;
  o.caustic_photons = 0;
  ShootResult r = shoot_photons(scene, o);
  EXPECT_TRUE(all_finite(r.global));
  double skipped = r.stats.to_json()["photons.global.nonfinite"]["value"].get<double>();
  EXPECT_GT(skipped, 0);
}

// Invalid options throw instead of running.
TEST(PhotonHardCases, OptionsAreValidated) {
  Scene scene(furnace_box(0.5f));
  ShootOptions o = quiet_options();
  o.global_photons = 10;
  o.max_depth = 0;
  EXPECT_THROW(shoot_photons(scene, o), std::invalid_argument);
  o.max_depth = 10;
  o.fractional_threshold = 1.5f;
  EXPECT_THROW(shoot_photons(scene, o), std::invalid_argument);
  o.fractional_threshold = 0.01f;
  o.global_photons = kMaxPhotonTarget + 1;
  EXPECT_THROW(shoot_photons(scene, o), std::invalid_argument);
  o.global_photons = 10;
  ShootResult r = shoot_photons(scene, o);
  EXPECT_GE(r.global.photons.size(), 10u);
  EXPECT_EQ(r.stats.to_json()["photons.bytes_per_photon"]["value"].get<double>(), 32.0);
}

}  // namespace
}  // namespace caustic
