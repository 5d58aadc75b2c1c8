// Photon mapping (`pm`, `pm-direct`) against exact answers, Mitsuba's references and `path`:
// - furnaces (a = 0.5, 0.95): within a bias bound of 1/(1-a) that tightens as photons grow
//   (99% t-intervals over 6 seeds: the photon maps' own noise is part of the error);
// - diffuse Cornell box and the default scene: relative MSE against Mitsuba's references
//   (tests/data/refs) below a threshold, and decreasing as photons and gather rays grow;
// - the irradiance cache against brute-force gathering: small difference, far fewer gathers;
// - hard cases: a wall between a lit and a dark room (light leaks), a light inside a glass
//   sphere, total internal reflection (the glass furnace), a tiny very bright light,
//   albedo 0.99; determinism across thread counts; the components; the command line.
// Why most bounds here are fixed: pm is biased at any finite photon count (density estimation
// blurs, the irradiance cache and the shadow map approximate), so "pm equals the exact answer"
// is no null hypothesis a test could accept at a stated alpha. What the tests bound is the
// size of that bias together with pm's noise: where the truth is known and seeds are cheap, a
// 99% t-interval over seeds must lie within the bound (furnaces, glass furnace); elsewhere
// the bound was set above the values measured over four seeds (the test's and three others:
// docs/pm.md lists them), so that it rests on no chosen seed. Each test fails for an error of
// a few percent, and the "able to fail" notes say what breaks it.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"
#include "render_util.h"
#include "scene_builder.h"
#include "stats.h"

namespace caustic {
namespace {

using test::render_scene;

using test::load;
using test::Loaded;

RenderOptions pm_options(uint64_t photons, uint32_t theta, uint32_t phi, uint32_t spp,
                         uint64_t seed) {
  RenderOptions o;
  o.method = Method::Pm;
  o.spp = spp;
  o.seed = seed;
  o.pm.global_photons = photons;
  o.pm.caustic_photons = photons;
  o.pm.gather_theta = theta;
  o.pm.gather_phi = phi;
  return o;
}

using test::film_mean;
using test::stat;

void expect_finite(const RenderResult& r, const std::string& what) {
  for (int y = 0; y < r.film.height(); ++y)
    for (int x = 0; x < r.film.width(); ++x) {
      Color v = r.film.value(x, y);
      ASSERT_TRUE(is_finite(v)) << what << " pixel " << x << "," << y;
      ASSERT_GE(min_component(v), 0) << what << " pixel " << x << "," << y;
    }
  EXPECT_EQ(stat(r, "nonfinite_samples"), 0) << what;
}

// ---------------------------------------------------------------------------------------
// Furnaces

// Six seeds per photon count N in {n0, 4 n0, 16 n0}: the error of the mean over seeds plus
// its 99% t-interval half-width (t_{0.995, 5} = 4.03 standard errors) must lie below
// bound(N) = b x sqrt(16 n0 / N), so the bias bound halves per 4x photons; and the RMS error
// over seeds (bias and the photon maps' noise) must shrink by at least 1.5 from n0 to 16 n0.
void check_furnace(const std::string& name, double albedo, Method method, uint64_t n0, double b,
                   uint32_t spp) {
  Loaded s = load(name);
  const double exact = 1.0 / (1.0 - albedo);
  double rms[3];
  int i = 0;
  for (uint64_t n : {n0, 4 * n0, 16 * n0}) {
    std::vector<double> means;
    double se2 = 0;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
      RenderOptions o = pm_options(n, 4, 16, spp, seed);
      o.method = method;
      o.pm.caustic_photons = 0;  // no ideal specular surface
      o.pm.irradiance_cache = false;
      RenderResult r = render_scene(*s.scene, s.cam, 8, 8, o);
      double m = film_mean(r.film);
      means.push_back(m);
      se2 += (m - exact) * (m - exact);
    }
    test::MeanVar mv = test::mean_var(means);
    const double bound = b * std::sqrt(16.0 * n0 / n);
    const double reach = (std::fabs(mv.mean - exact) + 4.03 * mv.standard_error()) / exact;
    rms[i++] = std::sqrt(se2 / means.size()) / exact;
    std::printf(
        "%s %s %6llu photons: mean %.4f (exact %.4f) +- %.4f, RMS error %.2f%%, 99%% reach %.2f%% "
        "(bound "
        "%.2f%%)\n",
        name.c_str(), std::string(method_name(method)).c_str(), static_cast<unsigned long long>(n),
        mv.mean, exact, mv.standard_error(), 100 * rms[i - 1], 100 * reach, 100 * bound);
    EXPECT_LT(reach, bound) << name << " " << n << " photons: mean " << mv.mean << " +- "
                            << mv.standard_error();
  }
  EXPECT_LT(rms[2], rms[0] / 1.5) << name << ": RMS error " << rms[0] << " at " << n0
                                  << " photons, " << rms[2] << " at " << 16 * n0;
}

// Able to fail: counting emission at gather ends (+25% at a = 0.5, +4.5% at 0.95) fails
// the bounds. (The cone filter on radiance photons, +0.7% at 320k photons, stays inside the bound.)
// At a = 0.5 photon paths are short and the maps converge fast: the ladder starts at 2k.
TEST(PmFurnace, HalfWithinBiasBound) {
  check_furnace("furnace-0.5", 0.5, Method::Pm, 2000, 0.01, 8);
}
TEST(PmFurnace, NinetyFiveWithinBiasBound) {
  check_furnace("furnace-0.95", 0.95, Method::Pm, 20000, 0.02, 2);
}
TEST(PmFurnace, DirectVariantNinetyFive) {
  check_furnace("furnace-0.95", 0.95, Method::PmDirect, 20000, 0.02, 8);
}

// ---------------------------------------------------------------------------------------
// Against the Mitsuba references

struct Ladder {
  uint64_t photons;
  uint32_t theta, phi;
};
constexpr Ladder kLadder[] = {{20000, 2, 8}, {80000, 4, 16}, {320000, 8, 32}};

/// A Mitsuba reference (tests/data/refs) box-filtered down to w x w: with a box pixel filter a
/// pixel of the small image is exactly the mean of the pixels it covers, so this is the
/// reference at w x w with (its width / w)^2 times its samples per pixel.
Image reference_at(const std::string& file, int w) {
  const Image big = read_image(std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/" + file);
  const int f = big.width / w;
  EXPECT_EQ(big.width, f * w);
  EXPECT_EQ(big.height, f * w);
  Image r;
  r.width = r.height = w;
  r.channels = {"R", "G", "B"};
  r.pixels.assign(static_cast<size_t>(w) * w * 3, 0.0f);
  for (int y = 0; y < w; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        for (int j = 0; j < f; ++j)
          for (int i = 0; i < f; ++i) sum += big.at(x * f + i, y * f + j, c);
        r.pixels[(static_cast<size_t>(y) * w + x) * 3 + c] = static_cast<float>(sum / (f * f));
      }
  return r;
}

// relMSE of pm (64 spp, cache on, 32x32) against Mitsuba's reference of the same view
// (cornell-diffuse: 256x256 at 7680 spp, cornell-box: 64x64 at 65536 spp, both box-filtered
// down to 32x32: 491520 and 262144 spp a pixel; their own relMSE below 1e-5). Each rung must
// improve on the last (photon bias and gather noise fall, next-event noise is the same: the
// same sampler dimensions).
// Why fixed bounds: pm is biased at any finite photon count (density estimation blurs, the
// cache interpolates), so "pm equals the reference" is no null hypothesis to test at an alpha;
// the final relMSE is bounded instead, above its spread over seeds. (Against a 4096-spp path
// render of its own, as this test was, the default scene's relMSE went 0.0015-0.0046 over four
// seeds, the reference's caustic noise included, and the bound 0.0045 held on three of them.)
// The last rung's image mean must also be within `mean_tolerance` of the reference's: a
// missing caustic map (L S+ D) darkens the default scene by 2.4-3.2% but moves its relMSE
// only to 0.0034-0.0044, within the spread.
void check_ladder(const std::string& name, const Image& ref, double final_threshold,
                  double mean_tolerance) {
  Loaded s = load(name);
  constexpr int kW = 32;
  double prev = 1e30, ref_mean = 0, mean = 0;
  for (int y = 0; y < kW; ++y)
    for (int x = 0; x < kW; ++x) ref_mean += average(ref.rgb(x, y)) / (kW * kW);
  for (const Ladder& l : kLadder) {
    RenderOptions o = pm_options(l.photons, l.theta, l.phi, 64, 3);
    RenderResult r = render_scene(*s.scene, s.cam, kW, kW, o);
    expect_finite(r, name);
    double e = relative_mse(r.film, ref);
    std::printf("%s: %6llu photons, %ux%u gather: relMSE %.5f, mean %.4f (reference %.4f)\n",
                name.c_str(), static_cast<unsigned long long>(l.photons), l.theta, l.phi, e,
                film_mean(r.film), ref_mean);
    EXPECT_LT(e, prev) << name << ": relMSE did not decrease at " << l.photons << " photons";
    prev = e;
    mean = film_mean(r.film);
  }
  EXPECT_LT(prev, final_threshold) << name;
  EXPECT_NEAR(mean / ref_mean, 1.0, mean_tolerance)
      << name << ": mean " << mean << ", reference " << ref_mean;
}

// Measured over pm seeds 3-6, the last rung: relMSE 0.00049-0.00056 and mean 0.1-1.3% low
// (cornell-diffuse), relMSE 0.00057-0.0031 and mean -0.6% to +0.4% (cornell-box). Able to
// fail: without the caustic map the default scene's mean is 2.4-3.2% low (seeds 3, 4).
TEST(PmVsMitsuba, CornellDiffuseLadder) {
  check_ladder("cornell-diffuse", reference_at("cornell-diffuse/cornell-diffuse.exr", 32), 0.001,
               0.02);
}
TEST(PmVsMitsuba, DefaultSceneLadder) {
  check_ladder("cornell-box", reference_at("cornell-box-64.exr", 32), 0.0045, 0.015);
}

// ---------------------------------------------------------------------------------------
// Irradiance cache

// Same seed, cache on and off at 96x96: the image-level relMSE between them must stay below
// 2e-3 (the brute-force image's own gather noise is part of it) and the means within 1%;
// the cache must trace under 15% of the gather rays brute force needs. Fixed bounds: the
// cache's difference from brute force is its interpolation error, not noise; over seeds
// 11-14 the relMSE was 0.00080-0.00087, the means 0.04-0.16% apart, 10.0-10.2% of the
// gather rays traced, 95.5-95.7% interpolated.
TEST(PmCache, CloseToBruteForceWithFarFewerGathers) {
  Loaded s = load("cornell-box");
  constexpr int kW = 96;
  RenderOptions o = pm_options(100000, 4, 16, 4, 11);
  o.pm.caustic_photons = 50000;
  o.pm.irradiance_cache = false;
  RenderResult off = render_scene(*s.scene, s.cam, kW, kW, o);
  o.pm.irradiance_cache = true;
  RenderResult on = render_scene(*s.scene, s.cam, kW, kW, o);
  const double rays_off = stat(off, "gather_rays");
  const double rays_on = stat(on, "gather_rays") + stat(on, "pm.cache.overture_gather_rays");
  const double diff = relative_mse(on.film, off.film),
               fraction = stat(on, "pm.cache.interpolated_fraction");
  std::printf(
      "cache: %.0f records, %.1f%% of first hits interpolated, gather rays %.0f vs %.0f (%.1f%%), "
      "relMSE "
      "on vs off %.5f, means %.4f vs %.4f\n",
      stat(on, "pm.cache.records"), 100 * fraction, rays_on, rays_off, 100 * rays_on / rays_off,
      diff, film_mean(on.film), film_mean(off.film));
  EXPECT_LT(diff, 2e-3);
  EXPECT_NEAR(film_mean(on.film) / film_mean(off.film), 1.0, 0.01);
  EXPECT_LT(rays_on, 0.15 * rays_off);
  EXPECT_GT(fraction, 0.9);
}

// ---------------------------------------------------------------------------------------
// Hard cases, built in code

/// An axis-aligned quad with its normal along `n` (the winding chosen to match).
void quad(SceneData& s, Vec3 p, Vec3 a, Vec3 b, Vec3 n, uint32_t m) {
  if (dot(cross(a, b), n) < 0) std::swap(a, b);
  test::add_quad(s, p, a, b, m);
}

/// The six inward faces of the box [lo, hi].
void room(SceneData& s, Vec3 lo, Vec3 hi, uint32_t m) {
  Vec3 d = hi - lo;
  Vec3 x(d.x, 0, 0), y(0, d.y, 0), z(0, 0, d.z);
  quad(s, lo, x, z, {0, 1, 0}, m);       // floor
  quad(s, lo + y, x, z, {0, -1, 0}, m);  // ceiling
  quad(s, lo, x, y, {0, 0, 1}, m);       // back
  quad(s, lo + z, x, y, {0, 0, -1}, m);  // front
  quad(s, lo, y, z, {1, 0, 0}, m);       // left
  quad(s, lo + x, y, z, {-1, 0, 0}, m);  // right
}

/// A UV sphere (outward CCW), flat shaded.
void sphere(SceneData& s, Vec3 c, float r, uint32_t m, int seg = 24, int rings = 12) {
  auto pt = [&](int i, int j) {
    float th = kPi * i / rings, ph = 2 * kPi * j / seg;
    return c + r * Vec3(std::sin(th) * std::cos(ph), std::cos(th), -std::sin(th) * std::sin(ph));
  };
  auto tri = [&](Vec3 a, Vec3 b, Vec3 d) {
    if (length(cross(b - a, d - a)) < 1e-9f) return;
    uint32_t base = static_cast<uint32_t>(s.positions.size());
    for (Vec3 q : {a, b, d}) {
      s.positions.push_back(q);
      s.normals.push_back({});
      s.uvs.push_back({});
    }
    s.triangles.push_back({{base, base + 1, base + 2}, m, false, false});
  };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < seg; ++j) {
      Vec3 a = pt(i, j), b = pt(i + 1, j), d = pt(i + 1, j + 1), e = pt(i, j + 1);
      tri(a, b, d);
      tri(a, d, e);
    }
}

Material glass() {
  Material m;
  m.kind = MaterialKind::Dielectric;
  m.base_color = Color(1.0f);
  m.roughness = 0;
  m.ior = 1.5f;
  return m;
}

// Two rooms sharing a zero-thickness wall at x = 0, the light in the left one: everything
// the camera sees in the right room is exactly black (path renders 0). The floors are one
// plane, so photons of the lit floor lie within reach of dark-floor points at the wall's foot
// (Jensen's light leak); the estimates read only photons visible from the point, so the dark
// view stays black (below 1e-4 of the lit room's mean).
TEST(PmHard, WallBetweenRoomsLeakBound) {
  SceneData d;
  d.materials = {test::lambert(Color(0.7f)), test::lambert(Color(0.0f), Color(20.0f))};
  room(d, {-2, 0, -1}, {2, 2, 1}, 0);
  quad(d, {0, 0, -1}, {0, 2, 0}, {0, 0, 2}, {1, 0, 0}, 0);  // the wall (two-sided)
  quad(d, {-1.25f, 1.99f, -0.25f}, {0.5f, 0, 0}, {0, 0, 0.5f}, {0, -1, 0}, 1);
  Camera dark = test::camera_at({1.8f, 1.0f, 0.9f}, {0.0f, 0.3f, -0.6f}, 1.0f);
  Camera lit = test::camera_at({-1.8f, 1.0f, 0.9f}, {0.0f, 0.3f, -0.6f}, 1.0f);
  Scene scene(std::move(d));
  double leak[2][2];
  for (int i = 0; i < 2; ++i) {
    for (int m = 0; m < 2; ++m) {
      RenderOptions o = pm_options(i == 0 ? 50000 : 400000, 4, 16, 4, 5);
      o.method = m == 0 ? Method::Pm : Method::PmDirect;
      o.pm.caustic_photons = 0;
      RenderResult rd = render_scene(scene, dark, 24, 24, o);
      RenderResult rl = render_scene(scene, lit, 24, 24, o);
      expect_finite(rd, "dark room");
      EXPECT_GT(film_mean(rl.film), 0.05);
      leak[i][m] = film_mean(rd.film) / film_mean(rl.film);
    }
    std::printf(
        "light leak through the wall, %s photons: pm %.3f%%, pm-direct %.3f%% of the lit room\n",
        i == 0 ? "50k" : "400k", 100 * leak[i][0], 100 * leak[i][1]);
  }
  // With the visibility test of the photons an estimate reads (final_gather.h, photon_visible)
  // the leak is gone: measured pm 0 and pm-direct 5.5e-6 at both counts. The bound is 1e-4 of
  // the lit room: without the test, pm leaked 1.8 % (50k) and 0.63 % (400k).
  for (int i = 0; i < 2; ++i)
    for (int m = 0; m < 2; ++m) EXPECT_LT(leak[i][m], 1e-4) << (m ? "pm-direct" : "pm") << i;
}

// A small emissive cube inside a glass sphere lights the room only through the glass: next-
// event estimation is always shadowed, everything comes from the caustic and global maps.
// Finite and stable: two seeds agree within 5%, and pm's mean is within 10% of a light-
// traced reference (light tracing handles L S+ D paths well; path tracing does not). Fixed
// bounds: the first is a stability bound (an estimator that blows up through the glass
// differs by far more), the second bounds pm's bias through the caustic map. Over seed
// pairs (1, 2) to (4, 5) the two seeds differed by 0.3-1.6% and pm was 1.2-3.2% below light
// tracing.
TEST(PmHard, LightInsideGlassSphere) {
  SceneData d;
  d.materials = {test::lambert(Color(0.7f)), test::lambert(Color(0.0f), Color(200.0f)), glass()};
  room(d, {-1, 0, -1}, {1, 2, 1}, 0);
  sphere(d, {0, 1.2f, 0}, 0.3f, 2);
  const float h = 0.05f;
  Vec3 c(0, 1.2f, 0), lo = c - Vec3(h);
  Vec3 x(2 * h, 0, 0), y(0, 2 * h, 0), z(0, 0, 2 * h);
  quad(d, lo, x, z, {0, -1, 0}, 1);
  quad(d, lo + y, x, z, {0, 1, 0}, 1);
  quad(d, lo, x, y, {0, 0, -1}, 1);
  quad(d, lo + z, x, y, {0, 0, 1}, 1);
  quad(d, lo, y, z, {-1, 0, 0}, 1);
  quad(d, lo + x, y, z, {1, 0, 0}, 1);
  Camera cam =
      test::camera_at({0.9f, 0.3f, 0.9f}, {-0.5f, 0, -0.9f}, 0.8f);  // the sphere out of view
  Scene scene(std::move(d));
  std::vector<double> means;
  for (uint64_t seed : {1u, 2u}) {
    RenderOptions o = pm_options(100000, 4, 16, 4, seed);
    RenderResult r = render_scene(scene, cam, 16, 16, o);
    expect_finite(r, "light in glass");
    means.push_back(film_mean(r.film));
  }
  RenderOptions ol;
  ol.method = Method::Light;
  ol.spp = 256;
  ol.seed = 3;
  const double ref = film_mean(render_scene(scene, cam, 16, 16, ol).film);
  std::printf("light inside glass: pm means %.4f, %.4f; light tracing %.4f\n", means[0], means[1],
              ref);
  EXPECT_GT(means[0], 0.01);
  EXPECT_NEAR(means[0] / means[1], 1.0, 0.05);
  EXPECT_NEAR(0.5 * (means[0] + means[1]) / ref, 1.0, 0.10);
}

// furnace-glass: a lossless glass sphere in the a = 0.5 furnace leaves the radiance 2
// everywhere, through the glass too (internal reflection and total internal reflection
// included). Centre block (through the glass) and whole image within 3% of 2 including the
// 99% t-interval over 8 seeds (t_{0.995, 7} = 3.50 standard errors).
// Able to fail: ending eye paths at reflections inside the glass darkens the centre by 3.5%.
TEST(PmHard, TotalInternalReflectionGlassFurnace) {
  Loaded s = load("furnace-glass");
  std::vector<double> centre, whole;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    RenderOptions o = pm_options(200000, 4, 16, 8, seed);
    o.pm.caustic_photons = 100000;
    RenderResult r = render_scene(*s.scene, s.cam, 24, 24, o);
    expect_finite(r, "furnace-glass");
    double c = 0;
    for (int ch = 0; ch < 3; ++ch) c += test::block_mean(r.film, 8, 8, 8, 8, ch) / 3;
    centre.push_back(c);
    whole.push_back(film_mean(r.film));
  }
  test::MeanVar mc = test::mean_var(centre), mw = test::mean_var(whole);
  std::printf("furnace-glass: centre %.4f +- %.4f, whole %.4f +- %.4f (exact 2)\n", mc.mean,
              mc.standard_error(), mw.mean, mw.standard_error());
  EXPECT_LT(std::fabs(mc.mean - 2) + 3.50 * mc.standard_error(), 0.06) << "through the glass";
  EXPECT_LT(std::fabs(mw.mean - 2) + 3.50 * mw.standard_error(), 0.06) << "whole image";
}

// A 1 cm square light of the Cornell light's power (radiance 2500 x 20): next-event
// estimation sees a near point light, photons leave from one spot. pm within 5% of path: a
// bias bound (pm's estimate of so concentrated a source is biased low); over seeds 4-7 pm was
// 2.0-2.6% below path.
TEST(PmHard, TinyVeryBrightLight) {
  SceneData d;
  d.materials = {test::lambert(Color(0.7f)), test::lambert(Color(0.63f, 0.065f, 0.05f)),
                 test::lambert(Color(0.0f), Color(50000.0f))};
  room(d, {-1, 0, -1}, {1, 2, 1}, 0);
  quad(d, {-0.005f, 1.99f, -0.005f}, {0.01f, 0, 0}, {0, 0, 0.01f}, {0, -1, 0}, 2);
  quad(d, {-0.3f, 0, -0.3f}, {0.6f, 0, 0}, {0, 0.8f, 0}, {0, 0, 1}, 1);  // a red panel
  Camera cam = test::camera_at({0, 1.0f, 0.95f}, {0, 0.7f, -1}, 1.3f);
  Scene scene(std::move(d));
  RenderOptions o = pm_options(100000, 4, 16, 16, 4);
  o.pm.caustic_photons = 0;
  RenderResult r = render_scene(scene, cam, 16, 16, o);
  expect_finite(r, "tiny light");
  RenderOptions op;
  op.method = Method::Path;
  op.spp = 1024;
  op.seed = 8;
  RenderResult p = render_scene(scene, cam, 16, 16, op);
  std::printf("tiny bright light: pm %.4f, path %.4f\n", film_mean(r.film), film_mean(p.film));
  EXPECT_NEAR(film_mean(r.film) / film_mean(p.film), 1.0, 0.05);
}

// A closed cube, emission 1, albedo 0.99: L = 1/(1-a) = 100 everywhere; photon paths
// average 100 bounces. Finite, and within 4% of 100: a bias bound (edges bias the estimate
// low); over seeds 6-9 pm gave 98.2-99.4.
TEST(PmHard, AlbedoNinetyNine) {
  SceneData d;
  d.materials = {test::lambert(Color(0.99f), Color(1.0f))};
  room(d, {-1, -1, -1}, {1, 1, 1}, 0);
  Camera cam = test::camera_at({0, 0, 0}, {0.3f, -0.2f, -1}, 1.2f);
  Scene scene(std::move(d));
  RenderOptions o = pm_options(400000, 4, 16, 2, 6);
  o.pm.caustic_photons = 0;
  RenderResult r = render_scene(scene, cam, 12, 12, o);
  expect_finite(r, "albedo 0.99");
  std::printf("albedo 0.99 box: pm %.3f (exact 100)\n", film_mean(r.film));
  EXPECT_NEAR(film_mean(r.film), 100.0, 4.0);
}

// ---------------------------------------------------------------------------------------
// Determinism, components, options

TEST(PmDeterminism, SameImageAtOneAndTwoThreads) {
  Loaded s = load("cornell-box");
  for (Method m : {Method::Pm, Method::PmDirect}) {
    RenderOptions o = pm_options(30000, 2, 8, 2, 7);
    o.method = m;
    o.pm.shadow_map = true;
    std::vector<Color> one, two;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      RenderResult r = render_scene(*s.scene, s.cam, 40, 40, o);
      for (int i = 0; i < 40 * 40; ++i) one.push_back(r.film.value(i % 40, i / 40));
    }
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      RenderResult r = render_scene(*s.scene, s.cam, 40, 40, o);
      for (int i = 0; i < 40 * 40; ++i) two.push_back(r.film.value(i % 40, i / 40));
    }
    for (size_t i = 0; i < one.size(); ++i)
      ASSERT_TRUE(one[i] == two[i]) << method_name(m) << " pixel " << i;
  }
}

// direct + specular + caustic + indirect = the image, per pixel; the cache layer's fractions
// add up to the Lambertian first hits.
TEST(PmLayers, ComponentsAddUpToTheImage) {
  Loaded s = load("cornell-box");
  RenderOptions o = pm_options(30000, 2, 8, 2, 9);
  o.layers.direct = o.layers.specular = o.layers.caustic = o.layers.indirect = o.layers.cache =
      true;
  RenderResult r = render_scene(*s.scene, s.cam, 32, 32, o);
  Image img = r.film.develop();
  auto ch = [&](const std::string& name) {
    auto it = std::find(img.channels.begin(), img.channels.end(), name);
    EXPECT_NE(it, img.channels.end()) << name;
    return static_cast<int>(it - img.channels.begin());
  };
  const int dr = ch("direct.R"), sr = ch("specular.R"), cr = ch("caustic.R"), ir = ch("indirect.R");
  const int ci = ch("cache.interpolated"), cc = ch("cache.computed"), rec = ch("cache.records");
  double specular = 0, caustic = 0, records = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      for (int c = 0; c < 3; ++c) {
        double sum = img.at(x, y, dr + c) + img.at(x, y, sr + c) + img.at(x, y, cr + c) +
                     img.at(x, y, ir + c);
        ASSERT_NEAR(sum, img.at(x, y, c), 1e-4 * (1 + img.at(x, y, c))) << x << "," << y;
      }
      EXPECT_LE(img.at(x, y, ci) + img.at(x, y, cc), 1.0f + 1e-6f);
      specular += img.at(x, y, sr);
      caustic += img.at(x, y, cr);
      records += img.at(x, y, rec);
    }
  EXPECT_GT(specular, 0);  // the spheres
  EXPECT_GT(caustic, 0);   // under the glass sphere
  EXPECT_EQ(records, stat(r, "pm.cache.records"));
}

// The shadow map skips most shadow rays in the Cornell box at a negligible image change.
// Fixed bounds: the shadow map approximates visibility (a bias, the same seed on and off), the
// test bounds it; measured 90.5% skipped, relMSE 6e-5, means 0.05% apart.
TEST(PmShadowMap, SkipsMostShadowRays) {
  Loaded s = load("cornell-diffuse");
  RenderOptions o = pm_options(100000, 4, 16, 16, 12);
  o.pm.caustic_photons = 0;
  RenderResult off = render_scene(*s.scene, s.cam, 32, 32, o);
  o.pm.shadow_map = true;
  RenderResult on = render_scene(*s.scene, s.cam, 32, 32, o);
  const double skipped = stat(on, "shadow_rays_skipped"), traced = stat(on, "shadow_rays");
  const double diff = relative_mse(on.film, off.film);
  std::printf(
      "shadow map: %.1f%% of shadow rays skipped, relMSE vs shadow rays %.5f, means %.4f vs %.4f\n",
      100 * skipped / (skipped + traced), diff, film_mean(on.film), film_mean(off.film));
  EXPECT_GT(skipped, 0.6 * (skipped + traced));
  EXPECT_EQ(stat(off, "shadow_rays_skipped"), 0);
  EXPECT_LT(diff, 1e-3);
  EXPECT_NEAR(film_mean(on.film) / film_mean(off.film), 1.0, 0.01);
}

TEST(PmAllScenes, FiniteOnEveryShippedScene) {
  for (const char* name :
       {"cornell-box", "cornell-diffuse", "glossy", "furnace-0.95", "furnace-glass"}) {
    Loaded s = load(name);
    for (Method m : {Method::Pm, Method::PmDirect}) {
      RenderOptions o = pm_options(20000, 2, 8, 2, 1);
      o.method = m;
      o.pm.caustic_photons = 5000;
      RenderResult r = render_scene(*s.scene, s.cam, 24, 24, o);
      expect_finite(r, std::string(name) + " " + std::string(method_name(m)));
      EXPECT_GT(film_mean(r.film), 0) << name << " " << method_name(m) << " rendered black";
    }
  }
}

TEST(PmOptions, InvalidOptionsThrow) {
  Loaded s = load("cornell-diffuse");
  auto bad = [&](auto change) {
    RenderOptions o = pm_options(1000, 2, 2, 1, 0);
    change(o.pm);
    EXPECT_THROW(render_scene(*s.scene, s.cam, 4, 4, o), std::invalid_argument);
  };
  bad([](PhotonMappingOptions& p) { p.global_photons = kMaxPhotons + 1; });
  bad([](PhotonMappingOptions& p) { p.k = 0; });
  bad([](PhotonMappingOptions& p) { p.max_radius = -1; });
  bad([](PhotonMappingOptions& p) { p.gather_theta = 0; });
  bad([](PhotonMappingOptions& p) { p.cache.accuracy = 0; });
  bad([](PhotonMappingOptions& p) { p.cache.max_pixels = p.cache.min_pixels / 2; });
  bad([](PhotonMappingOptions& p) { p.cache.finest_stride = 0; });
}

TEST(PmCli, FlagsLayersAndStats) {
  test::TempDir tmp("caustic-pm");
  auto path = [&](const char* n) { return (tmp.path() / n).string(); };
  auto r = test::run_caustic({"render",
                              "--method",
                              "pm",
                              "--width",
                              "16",
                              "--height",
                              "12",
                              "--spp",
                              "1",
                              "--photons",
                              "5000",
                              "--caustic-photons",
                              "2000",
                              "--shadow-map",
                              "on",
                              "--shadow-photons",
                              "5000",
                              "--gather-rays",
                              "12",
                              "--k",
                              "30",
                              "--caustic-k",
                              "20",
                              "--filter",
                              "gaussian",
                              "--max-radius",
                              "0.2",
                              "--cache-accuracy",
                              "0.3",
                              "--aov",
                              "direct,specular,caustic,indirect,cache",
                              "-o",
                              path("pm.exr"),
                              "--stats",
                              path("pm.json"),
                              "-q"},
                             tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  Image img = read_image(path("pm.exr"));
  for (const char* c : {"direct.R", "specular.G", "caustic.B", "indirect.R", "cache.interpolated",
                        "cache.computed", "cache.records"})
    EXPECT_NE(std::find(img.channels.begin(), img.channels.end(), c), img.channels.end()) << c;
  auto j = nlohmann::json::parse(test::slurp(path("pm.json")));
  for (const char* k :
       {"pm.global.emitted", "pm.global.stored", "pm.caustic.stored", "pm.shadow.stored",
        "pm.cache.records", "gather_rays", "shadow_rays_skipped"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GE(j["pm.global.stored"]["value"].get<double>(), 5000);
  EXPECT_GT(j["pass_seconds"]["pm: photon shooting"].get<double>(), 0);
  for (std::vector<std::string> bad : {std::vector<std::string>{"--gather-rays", "0"},
                                       {"--irradiance-cache", "maybe"},
                                       {"--filter", "tent"},
                                       {"--photons", "-5"},
                                       {"--photons", "1.5"},
                                       {"--photons", "0", "--global-map", "on"},
                                       {"--aov", "caustic", "--method", "path"}}) {
    std::vector<std::string> a = {"render", "--width", "4", "-o", path("bad.exr"), "-q"};
    if (bad[0] != "--aov") a.insert(a.end(), {"--method", "pm"});
    a.insert(a.end(), bad.begin(), bad.end());
    auto b = test::run_caustic(a, tmp.path());
    EXPECT_EQ(b.status, 2) << bad[0] << ": " << b.err;
  }
  auto help = test::run_caustic({"render", "--help"}, tmp.path());
  std::string out = test::slurp(tmp.path() / "stdout");
  for (const char* f :
       {"--photons", "--caustic-photons", "--shadow-photons", "--k", "--caustic-k", "--max-radius",
        "--filter", "--gather-rays", "--irradiance-cache", "--cache-accuracy", "--cache-min-pixels",
        "--cache-max-pixels", "--shadow-map", "pm-direct"})
    EXPECT_NE(out.find(f), std::string::npos) << f;
}

}  // namespace
}  // namespace caustic
