// Tests of passes/irradiance_cache.h: Ward's weights and usable region, make_record on
// analytic radiance fields, the Ward-Heckbert gradients against finite differences of the
// exact irradiance of polygons (Lambert's formula), interpolation with and without
// gradients, the octree against a brute-force scan, neighbour clamping, determinism and
// degenerate inputs. Everything is deterministic (fixed seeds); tolerances are stated at each
// assertion. The gradient tolerances were checked to fail when the gradient is wrong: a
// sign flip, a missing 1/r, a 15 % scale error or dropping either boundary term of the
// translation gradient all fail GradientsMatchFiniteDifferences.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <vector>

#include "core/rng.h"
#include "passes/irradiance_cache.h"

namespace caustic {
namespace {

constexpr double kPiD = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------
// Analytic scenes: parallelograms c + u e1 + v e2 (u, v in [0,1]) emitting constant
// radiance, in front of a "sky" at infinity with radiance sky(w).

struct Quad {
  Vec3 c, e1, e2;
  Color L;
};

struct TestScene {
  std::vector<Quad> quads;
  std::function<Color(Vec3)> sky = [](Vec3) { return Color(0.0f); };
  Color sky_constant{0.0f};  // the sky's value when it is constant (for the exact irradiance)
};

// Closest hit of a ray with the quads (double precision), or inf.
double intersect(const Quad& q, Vec3 o, Vec3 d) {
  auto dd = [](Vec3 v) { return std::array<double, 3>{v.x, v.y, v.z}; };
  auto O = dd(o), D = dd(d), C = dd(q.c), E1 = dd(q.e1), E2 = dd(q.e2);
  auto crs = [](std::array<double, 3> a, std::array<double, 3> b) {
    return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                 a[0] * b[1] - a[1] * b[0]};
  };
  auto dt = [](std::array<double, 3> a, std::array<double, 3> b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  auto nrm = crs(E1, E2);
  double denom = dt(nrm, D);
  if (std::fabs(denom) < 1e-300) return kInf;
  std::array<double, 3> co{C[0] - O[0], C[1] - O[1], C[2] - O[2]};
  double t = dt(nrm, co) / denom;
  if (!(t > 0)) return kInf;
  std::array<double, 3> x{O[0] + t * D[0] - C[0], O[1] + t * D[1] - C[1], O[2] + t * D[2] - C[2]};
  // Solve x = u e1 + v e2 in the plane.
  double e11 = dt(E1, E1), e12 = dt(E1, E2), e22 = dt(E2, E2), x1 = dt(x, E1), x2 = dt(x, E2);
  double det = e11 * e22 - e12 * e12;
  double u = (x1 * e22 - x2 * e12) / det, v = (x2 * e11 - x1 * e12) / det;
  if (u < 0 || u > 1 || v < 0 || v > 1) return kInf;
  return t;
}

HemisphereGather gather(const TestScene& scene, Vec3 p, const Frame& frame, int m, int n,
                        uint64_t seed) {
  Pcg32 rng(seed, 7);
  std::vector<Vec2> jitter(static_cast<size_t>(m) * n);
  for (Vec2& u : jitter) u = rng.next_2d();
  HemisphereGather g;
  g.m = m;
  g.n = n;
  g.local_dirs = stratified_gather_directions(m, n, jitter);
  for (Vec3 local : g.local_dirs) {
    Vec3 d = frame.to_world(local);
    double best = kInf;
    Color L = scene.sky(d);
    for (const Quad& q : scene.quads) {
      double t = intersect(q, p, d);
      if (t < best) {
        best = t;
        L = q.L;
      }
    }
    g.radiance.push_back(L);
    g.distance.push_back(static_cast<float>(best));
  }
  return g;
}

using D3 = std::array<double, 3>;
D3 d3(Vec3 v) { return {v.x, v.y, v.z}; }
D3 sub(D3 a, D3 b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
D3 crs(D3 a, D3 b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dt(D3 a, D3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
D3 unit(D3 a) {
  double l = std::sqrt(dt(a, a));
  return {a[0] / l, a[1] / l, a[2] / l};
}

// Projected solid angle of a quad seen from p with normal n (Lambert's polygon formula:
// 1/2 sum over edges of the edge's angle times n . the edge plane's unit normal). The quad
// must lie entirely above the tangent plane.
double projected_solid_angle(const Quad& q, D3 p, D3 n) {
  D3 v[4] = {d3(q.c), d3(q.c + q.e1), d3(q.c + q.e1 + q.e2), d3(q.c + q.e2)};
  D3 a[4];
  for (int i = 0; i < 4; ++i) {
    a[i] = unit(sub(v[i], p));
    EXPECT_GT(dt(a[i], n), 0.05)
        << "quad vertex below the horizon: the exact formula does not apply";
  }
  double sum = 0;
  for (int i = 0; i < 4; ++i) {
    D3 b = a[(i + 1) % 4];
    double angle = std::acos(std::clamp(dt(a[i], b), -1.0, 1.0));
    sum += angle * dt(n, unit(crs(a[i], b)));
  }
  return 0.5 * std::fabs(sum);
}

// Exact irradiance at (p, n), one channel: sky constant minus what the (non-overlapping) quads
// hide of it, plus their own emission.
double exact_e(const TestScene& s, D3 p, D3 n, int ch) {
  double e = kPiD * s.sky_constant[ch];
  for (const Quad& q : s.quads)
    e += (q.L[ch] - s.sky_constant[ch]) * projected_solid_angle(q, p, n);
  return e;
}

D3 unit_axis(D3 a) { return unit(a); }

// Configurations for the gradient tests: a point (p, n) and a scene.
struct Config {
  const char* name;
  Vec3 p, n;
  TestScene scene;
};

std::vector<Config> configs() {
  std::vector<Config> out;
  {
    Config c{"overhead emitter, offset", Vec3(0, 0, 0), Vec3(0, 0, 1), {}};
    c.scene.quads.push_back(
        {Vec3(0.2f, -0.2f, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), Color(1, 0.5f, 0.25f)});
    out.push_back(c);
  }
  {
    Config c{"vertical emitting wall", Vec3(0, 0, 0), Vec3(0, 0, 1), {}};
    c.scene.quads.push_back(
        {Vec3(1.5f, -1, 0.2f), Vec3(0, 2, 0), Vec3(0, 0, 1.3f), Color(2, 2, 2)});
    out.push_back(c);
  }
  {
    Config c{"sky with a black occluder", Vec3(0, 0, 0), Vec3(0, 0, 1), {}};
    c.scene.sky_constant = Color(1.0f);
    c.scene.sky = [](Vec3) { return Color(1.0f); };
    c.scene.quads.push_back(
        {Vec3(0.0f, -0.5f, 0.5f), Vec3(0.6f, 0, 0), Vec3(0, 0.6f, 0), Color(0.0f)});
    out.push_back(c);
  }
  {
    Config c{"tilted normal, tilted emitter",
             Vec3(0.1f, 0.2f, -0.1f),
             normalize(Vec3(0.3f, -0.2f, 1)),
             {}};
    c.scene.quads.push_back({Vec3(-0.4f, -0.3f, 1.2f), Vec3(1.0f, 0, 0.3f), Vec3(0, 0.8f, -0.2f),
                             Color(0.7f, 1, 1.3f)});
    out.push_back(c);
  }
  {
    Config c{"two emitters at different distances", Vec3(0, 0, 0), Vec3(0, 0, 1), {}};
    c.scene.quads.push_back(
        {Vec3(-0.8f, -0.6f, 0.6f), Vec3(0.5f, 0, 0), Vec3(0, 0.5f, 0), Color(3, 3, 3)});
    c.scene.quads.push_back(
        {Vec3(0.4f, -1.5f, 2.5f), Vec3(1.5f, 0, 0), Vec3(0, 3, 0), Color(1, 1, 1)});
    out.push_back(c);
  }
  return out;
}

/// The settings these tests were written for (Ward's a = 0.2, radius clamps of 1.5 and 20
/// pixel footprints), not the renderer's defaults (CacheOptions{}, passes/options.h's pm):
/// the tests are about the cache's mechanics, whose expected values follow from these.
CacheOptions default_options() {
  CacheOptions o;
  o.accuracy = 0.2f;
  o.min_pixels = 1.5f;
  o.max_pixels = 20.0f;
  return o;
}

// ---------------------------------------------------------------------------------------
// Options and directions

TEST(IrradianceCacheOptions, Validate) {
  CacheOptions o = default_options();
  EXPECT_NO_THROW(o.validate());
  auto bad = [](auto change) {
    CacheOptions x = default_options();
    change(x);
    EXPECT_THROW(x.validate(), std::invalid_argument);
  };
  bad([](CacheOptions& x) { x.accuracy = 0; });
  bad([](CacheOptions& x) { x.accuracy = -0.1f; });
  bad([](CacheOptions& x) { x.accuracy = 10.5f; });
  bad([](CacheOptions& x) { x.accuracy = std::nanf(""); });
  bad([](CacheOptions& x) { x.min_pixels = 0; });
  bad([](CacheOptions& x) { x.min_pixels = 30; });  // above max_pixels (20)
  bad([](CacheOptions& x) { x.max_pixels = kInf; });
  bad([](CacheOptions& x) { x.min_pixels = std::nanf(""); });
  CacheOptions edge = default_options();
  edge.accuracy = 10;
  edge.min_pixels = edge.max_pixels = 3;
  EXPECT_NO_THROW(edge.validate());
  EXPECT_THROW(IrradianceCache(Bounds{}, CacheOptions{-1.0f}), std::invalid_argument);
}

TEST(IrradianceCacheGather, StratifiedDirections) {
  const int m = 7, n = 11;
  Pcg32 rng(3);
  std::vector<Vec2> jitter(m * n);
  for (Vec2& u : jitter) u = rng.next_2d();
  jitter[0] = {0, 0};
  jitter[m * n - 1] = {0x1.fffffep-1f, 0x1.fffffep-1f};  // grazing
  auto dirs = stratified_gather_directions(m, n, jitter);
  ASSERT_EQ(dirs.size(), size_t(m * n));
  for (int j = 0; j < m; ++j)
    for (int k = 0; k < n; ++k) {
      Vec3 d = dirs[j * n + k];
      Vec2 u = jitter[j * n + k];
      EXPECT_NEAR(length(d), 1.0, 1e-5);
      EXPECT_GE(d.z, 0);
      // sin^2 theta = (j + u) / M, phi = 2 pi (k + v) / N (exact within float rounding).
      double s2 = d.x * double(d.x) + d.y * double(d.y);
      EXPECT_NEAR(s2, (j + u.x) / m, 2e-6);
      double phi = std::atan2(double(d.y), double(d.x));
      if (phi < 0) phi += 2 * kPiD;
      if (j + u.x > 0) {
        EXPECT_NEAR(phi, 2 * kPiD * (k + u.y) / n, 1e-4) << j << " " << k;
      }
    }
  EXPECT_THROW(stratified_gather_directions(m, n, std::span<const Vec2>(jitter).first(5)),
               std::invalid_argument);
  EXPECT_THROW(stratified_gather_directions(0, n, {}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Weights and the usable region

CacheRecord simple_record(Vec3 p, Vec3 n, Color e, float r) {
  CacheRecord rec;
  rec.p = p;
  rec.n = n;
  rec.e = e;
  rec.r = r;
  return rec;
}

Bounds unit_bounds(float lo = -1, float hi = 1) {
  Bounds b;
  b.expand(Vec3(lo));
  b.expand(Vec3(hi));
  return b;
}

TEST(IrradianceCacheWeights, SingleRecordExactAtItsPosition) {
  CacheRecord rec = simple_record(Vec3(0.1f, 0.2f, 0.3f), normalize(Vec3(1, 2, 3)),
                                  Color(1.5f, 2.5f, 0.25f), 0.4f);
  rec.grad_t[0] = Color(3, -1, 2);  // gradients must not change the value at the record
  rec.grad_r[1] = Color(-4, 1, 1);
  for (bool gradients : {false, true}) {
    CacheOptions o = default_options();
    o.gradients = gradients;
    IrradianceCache cache(unit_bounds(), o);
    cache.insert(std::span(&rec, 1));
    auto e = cache.interpolate(rec.p, rec.n);
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(*e, rec.e);  // exact: one record, weight cancels
    // Anywhere it is usable, one record without gradients gives exactly its value.
    if (!gradients) {
      Frame f(rec.n);
      auto e2 = cache.interpolate(rec.p + 0.01f * f.s - 0.02f * f.t, rec.n);
      ASSERT_TRUE(e2.has_value());
      EXPECT_EQ(*e2, rec.e);
    }
  }
}

TEST(IrradianceCacheWeights, WeightedAverageOfTwo) {
  // Two records on the plane z = 0; gradients off; E = (w1 E1 + w2 E2) / (w1 + w2) with
  // w = 1 / (d / r + sqrt(1 - n.n_i)).
  CacheOptions o = default_options();
  o.gradients = false;
  o.accuracy = 1.0f;
  IrradianceCache cache(unit_bounds(), o);
  CacheRecord recs[2] = {
      simple_record(Vec3(0, 0, 0), Vec3(0, 0, 1), Color(1.0f), 1.0f),
      simple_record(Vec3(0.5f, 0, 0), normalize(Vec3(0, 0.1f, 1)), Color(3.0f), 0.8f)};
  cache.insert(recs);
  Vec3 p(0.2f, 0.1f, 0), n(0, 0, 1);
  double w1 = 1 / (std::sqrt(0.2 * 0.2 + 0.1 * 0.1) / 1.0);
  double w2 = 1 / (std::sqrt(0.3 * 0.3 + 0.1 * 0.1) / 0.8 + std::sqrt(1 - double(recs[1].n.z)));
  double expect = (w1 * 1 + w2 * 3) / (w1 + w2);
  auto e = cache.interpolate(p, n);
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->x, expect, 1e-5 * expect);
}

TEST(IrradianceCacheWeights, UsableRegionShrinksWithAccuracy) {
  const float r = 0.5f;
  CacheRecord rec = simple_record(Vec3(0, 0, 0), Vec3(0, 0, 1), Color(1.0f), r);
  double previous_reach = kInf;
  for (float a : {0.8f, 0.4f, 0.2f, 0.1f}) {
    CacheOptions o = default_options();
    o.accuracy = a;
    IrradianceCache cache(unit_bounds(), o);
    cache.insert(std::span(&rec, 1));
    // Distance: usable iff d / r < a, checked 1 % either side along several tangent directions.
    for (double angle = 0; angle < 6.28; angle += 0.7) {
      Vec3 dir(float(std::cos(angle)), float(std::sin(angle)), 0);
      EXPECT_TRUE(cache.covered(dir * (0.99f * a * r), rec.n)) << a;
      EXPECT_FALSE(cache.covered(dir * (1.01f * a * r), rec.n)) << a;
      EXPECT_FALSE(cache.interpolate(dir * (1.01f * a * r), rec.n).has_value());
    }
    // Normal: usable iff sqrt(1 - cos) < a (for a < 1), 1 % either side in 1 - cos.
    for (double f : {0.99, 1.01}) {
      double cos_t = 1 - f * a * a;
      Vec3 n(float(std::sqrt(1 - cos_t * cos_t)), 0, float(cos_t));
      EXPECT_EQ(cache.covered(rec.p, n), f < 1) << a << " " << f;
    }
    EXPECT_LT(a * r, previous_reach);
    previous_reach = a * r;
  }
}

TEST(IrradianceCacheWeights, RejectsFacingAwayAndInFront) {
  CacheRecord rec = simple_record(Vec3(0, 0, 0), Vec3(0, 0, 1), Color(1.0f), 1.0f);
  CacheOptions o = default_options();
  o.accuracy = 10;  // so that only the explicit tests reject
  IrradianceCache cache(unit_bounds(), o);
  cache.insert(std::span(&rec, 1));
  EXPECT_TRUE(cache.covered(Vec3(0.3f, 0, 0), Vec3(0, 0, 1)));
  EXPECT_FALSE(cache.covered(Vec3(0.3f, 0, 0), Vec3(0, 0, -1)));  // opposite
  EXPECT_FALSE(cache.covered(Vec3(0.3f, 0, 0), Vec3(1, 0, 0)));   // perpendicular (grazing)
  EXPECT_FALSE(cache.covered(Vec3(0.3f, 0, 0), normalize(Vec3(1, 0, -1e-3f))));
  // In front: p below the record (the record sits above p's tangent plane) -> rejected;
  // p above the record (the record lies behind p) -> accepted.
  EXPECT_FALSE(cache.covered(Vec3(0, 0, -0.05f), Vec3(0, 0, 1)));
  EXPECT_FALSE(cache.covered(Vec3(0.2f, 0, -0.05f), Vec3(0, 0, 1)));
  EXPECT_TRUE(cache.covered(Vec3(0, 0, 0.05f), Vec3(0, 0, 1)));
  EXPECT_TRUE(cache.covered(Vec3(0.2f, 0, 0.05f), Vec3(0, 0, 1)));
  // Default accuracy: the normal test alone rejects a 60 degree difference.
  IrradianceCache strict(unit_bounds(), default_options());
  strict.insert(std::span(&rec, 1));
  EXPECT_TRUE(strict.covered(Vec3(0.01f, 0, 0), Vec3(0, 0, 1)));
  EXPECT_FALSE(strict.covered(Vec3(0.01f, 0, 0), normalize(Vec3(std::sqrt(3.0f), 0, 1))));
}

// ---------------------------------------------------------------------------------------
// make_record on analytic radiance fields

HemisphereGather field_gather(int m, int n, uint64_t seed, const Frame& frame,
                              const std::function<Color(Vec3)>& L,
                              const std::function<float(Vec3)>& dist) {
  Pcg32 rng(seed, 11);
  std::vector<Vec2> jitter(static_cast<size_t>(m) * n);
  for (Vec2& u : jitter) u = rng.next_2d();
  HemisphereGather g;
  g.m = m;
  g.n = n;
  g.local_dirs = stratified_gather_directions(m, n, jitter);
  for (Vec3 local : g.local_dirs) {
    Vec3 w = frame.to_world(local);
    g.radiance.push_back(L(w));
    g.distance.push_back(dist(w));
  }
  return g;
}

float grad_norm(const Color g[3]) {
  float s = 0;
  for (int i = 0; i < 3; ++i) s += length_squared(g[i]);
  return std::sqrt(s);
}

TEST(IrradianceCacheRecord, ConstantRadiance) {
  Frame frame(normalize(Vec3(-0.3f, 0.5f, 0.8f)));
  Pcg32 drng(5);
  std::vector<float> dists;
  for (int i = 0; i < 16 * 32; ++i) dists.push_back(0.1f + 5 * drng.next_float());
  size_t idx = 0;
  auto g = field_gather(
      16, 32, 1, frame, [](Vec3) { return Color(2.0f, 1.0f, 0.5f); },
      [&](Vec3) { return dists[idx++]; });
  CacheRecord rec = make_record(Vec3(1, 2, 3), frame, g, 1e-4f, default_options());
  // E = pi L exactly (up to float rounding); both gradients vanish (to 1e-5 E).
  EXPECT_NEAR(rec.e.x, kPiD * 2, 1e-5 * kPiD * 2);
  EXPECT_NEAR(rec.e.y, kPiD * 1, 1e-5 * kPiD);
  EXPECT_NEAR(rec.e.z, kPiD * 0.5, 1e-5 * kPiD);
  EXPECT_EQ(grad_norm(rec.grad_t), 0.0f);  // no radiance differences across any boundary
  EXPECT_LT(grad_norm(rec.grad_r), 1e-5 * rec.e.x);
}

TEST(IrradianceCacheRecord, RadianceFieldsWithKnownIrradiance) {
  // L = cos^k(theta) about the normal: E = 2 pi / (k + 2). Stratified, so the error is small:
  // tolerance 0.5 %. The rotation gradient vanishes by symmetry up to the jitter noise of the
  // samples (measured 0.2-0.6 % of E): tolerance 2 % of E.
  Frame frame(normalize(Vec3(0.2f, -0.1f, 1)));
  for (int k : {1, 2, 4}) {
    auto g = field_gather(
        24, 48, 2 + k, frame, [&](Vec3 w) { return Color(float(std::pow(dot(w, frame.n), k))); },
        [](Vec3) { return kInf; });
    CacheRecord rec = make_record(Vec3(0.0f), frame, g, 1e-3f, default_options());
    double expect = 2 * kPiD / (k + 2);
    EXPECT_NEAR(rec.e.x, expect, 0.005 * expect) << k;
    EXPECT_LT(grad_norm(rec.grad_r), 0.02 * rec.e.x) << k;
    EXPECT_EQ(grad_norm(rec.grad_t), 0.0f) << k;  // all misses: no parallax
  }
  // L = 1 + b.w over the sphere (b fixed in the world): E(n) = pi + (2 pi / 3) n.b and the
  // rotation gradient is (2 pi / 3) n x b, so (n x n').grad_r = (2 pi / 3) (n' - n).b to first
  // order. Tolerance: 2 % of |grad| (cell discretisation, 32 x 64).
  Vec3 b(0.5f, -0.3f, 0.2f);
  for (Vec3 nn : {Vec3(0, 0, 1), normalize(Vec3(1, 1, 0.2f)), normalize(Vec3(-0.4f, 0.1f, -1))}) {
    Frame f(nn);
    auto g = field_gather(
        32, 64, 9, f, [&](Vec3 w) { return Color(1 + dot(b, w)); }, [](Vec3) { return kInf; });
    CacheRecord rec = make_record(Vec3(0.0f), f, g, 1e-3f, default_options());
    double e_expect = kPiD + 2 * kPiD / 3 * dot(nn, b);
    EXPECT_NEAR(rec.e.x, e_expect, 0.003 * e_expect);
    Vec3 expect = (2 * kPi / 3) * cross(nn, b);
    Vec3 got(rec.grad_r[0].x, rec.grad_r[1].x, rec.grad_r[2].x);
    EXPECT_LT(length(got - expect), 0.02 * length(expect)) << got.x << " " << got.y << " " << got.z;
  }
}

TEST(IrradianceCacheRecord, HarmonicMeanDistance) {
  Frame frame(normalize(Vec3(0.3f, 0.4f, -0.5f)));
  auto white = [](Vec3) { return Color(1.0f); };
  // Centre of a sphere of radius rho: every distance is rho, so R = rho (float rounding).
  for (float rho : {1e-3f, 0.37f, 250.0f}) {
    auto g = field_gather(8, 16, 4, frame, white, [&](Vec3) { return rho; });
    CacheRecord rec =
        make_record(Vec3(0.0f), frame, g, rho / 100, default_options());  // clamp [0.015, 0.2] rho
    EXPECT_NEAR(rec.r, std::clamp(rho, 0.015f * rho, 0.2f * rho), 1e-6 * rho);
    CacheRecord free =
        make_record(Vec3(0.0f), frame, g, rho / 1000, default_options());  // [0.0015, 0.02] rho
    EXPECT_NEAR(free.r, 0.02f * rho, 1e-6 * rho);  // R = rho clamped to 20 pixels
    CacheRecord unclamped =
        make_record(Vec3(0.0f), frame, g, rho, default_options());  // [1.5, 20] rho
    EXPECT_NEAR(unclamped.r, 1.5f * rho, 1e-6 * rho);
    CacheRecord exact =
        make_record(Vec3(0.0f), frame, g, 0.1f * rho, default_options());  // [0.15, 2] rho
    EXPECT_NEAR(exact.r, rho, 1e-5 * rho);
  }
  // A plane at height h: 1/r = cos(theta)/h, whose cosine-weighted mean is 2/(3h), so
  // R = 1.5 h (stratified estimate, tolerance 0.5 %).
  const float h = 2.0f;
  auto g = field_gather(32, 32, 6, frame, white, [&](Vec3 w) { return h / dot(w, frame.n); });
  CacheRecord rec = make_record(Vec3(0.0f), frame, g, 0.2f, default_options());
  EXPECT_NEAR(rec.r, 1.5 * h, 0.005 * 1.5 * h);
  // Some misses add 0 to the sum: half the rays at distance 1, half missing -> R = 2.
  size_t i = 0;
  auto half = field_gather(8, 16, 7, frame, white, [&](Vec3) { return (i++ % 2) ? 1.0f : kInf; });
  EXPECT_NEAR(make_record(Vec3(0.0f), frame, half, 0.2f, default_options()).r, 2.0f, 1e-5);
}

// ---------------------------------------------------------------------------------------
// Gradients against finite differences of the exact irradiance

struct FdGradients {
  double t[2][3], r[2][3];  // [s or t axis][channel]
};

FdGradients finite_differences(const Config& c, const Frame& frame, double delta) {
  FdGradients fd{};
  D3 p = d3(c.p), n = d3(frame.n);
  Vec3 axes[2] = {frame.s, frame.t};
  for (int a = 0; a < 2; ++a) {
    D3 ax = d3(axes[a]);
    D3 pp = {p[0] + delta * ax[0], p[1] + delta * ax[1], p[2] + delta * ax[2]};
    D3 pm = {p[0] - delta * ax[0], p[1] - delta * ax[1], p[2] - delta * ax[2]};
    // Rotation of n about axis ax by +-delta: n' = n cos + (ax x n) sin.
    D3 axn = crs(ax, n);
    D3 np = unit_axis({n[0] * std::cos(delta) + axn[0] * std::sin(delta),
                       n[1] * std::cos(delta) + axn[1] * std::sin(delta),
                       n[2] * std::cos(delta) + axn[2] * std::sin(delta)});
    D3 nm = unit_axis({n[0] * std::cos(delta) - axn[0] * std::sin(delta),
                       n[1] * std::cos(delta) - axn[1] * std::sin(delta),
                       n[2] * std::cos(delta) - axn[2] * std::sin(delta)});
    for (int ch = 0; ch < 3; ++ch) {
      fd.t[a][ch] = (exact_e(c.scene, pp, n, ch) - exact_e(c.scene, pm, n, ch)) / (2 * delta);
      // (n x n').grad_r = sin(delta) ax.grad_r for this rotation.
      fd.r[a][ch] =
          (exact_e(c.scene, p, np, ch) - exact_e(c.scene, p, nm, ch)) / (2 * std::sin(delta));
    }
  }
  return fd;
}

TEST(IrradianceCacheGradients, GradientsMatchFiniteDifferences) {
  // For each configuration: a 128 x 512 gather by ray casting the analytic scene; its
  // gradients projected on the tangent axes s, t must match central differences (delta = 1e-3)
  // of the exact irradiance within 10 % of the finite-difference gradient's length, per
  // channel: |g_record - g_fd| <= 0.10 |g_fd|. The irradiance itself: within 0.5 %.
  for (const Config& c : configs()) {
    Frame frame(c.n);
    auto g = gather(c.scene, c.p, frame, 128, 512, 42);
    CacheRecord rec = make_record(c.p, frame, g, 1e-4f, default_options());
    FdGradients fd = finite_differences(c, frame, 1e-3);
    for (int ch = 0; ch < 3; ++ch) {
      double e = exact_e(c.scene, d3(c.p), d3(frame.n), ch);
      EXPECT_NEAR(rec.e[ch], e, 0.005 * e) << c.name;
      Vec3 gt(rec.grad_t[0][ch], rec.grad_t[1][ch], rec.grad_t[2][ch]);
      Vec3 gr(rec.grad_r[0][ch], rec.grad_r[1][ch], rec.grad_r[2][ch]);
      EXPECT_LT(std::fabs(dot(gt, frame.n)), 1e-5 * length(gt) + 1e-9)
          << "translation gradient leaves the tangent plane";
      double ts = dot(gt, frame.s), tt = dot(gt, frame.t), rs = dot(gr, frame.s),
             rt = dot(gr, frame.t);
      double t_err = std::hypot(ts - fd.t[0][ch], tt - fd.t[1][ch]),
             t_len = std::hypot(fd.t[0][ch], fd.t[1][ch]);
      double r_err = std::hypot(rs - fd.r[0][ch], rt - fd.r[1][ch]),
             r_len = std::hypot(fd.r[0][ch], fd.r[1][ch]);
      EXPECT_LT(t_err, 0.10 * t_len)
          << c.name << " ch " << ch << ": translation (" << ts << ", " << tt
          << ") vs finite differences (" << fd.t[0][ch] << ", " << fd.t[1][ch] << ")";
      EXPECT_LT(r_err, 0.10 * r_len)
          << c.name << " ch " << ch << ": rotation (" << rs << ", " << rt
          << ") vs finite differences (" << fd.r[0][ch] << ", " << fd.r[1][ch] << ")";
      // Power: the gradients are not negligible in these configurations.
      EXPECT_GT(t_len, 0.05 * e) << c.name;
      EXPECT_GT(r_len, 0.05 * e) << c.name;
    }
  }
}

TEST(IrradianceCacheGradients, CoarseGatherStillClose) {
  // A practical gather (32 x 64) over 32 seeds: the mean translation and rotation gradients
  // along the finite-difference direction are within 10 % of its length (a bias check: the
  // per-seed RMS spread is 2-8 %, so the mean's standard error is under 1.5 %; measured
  // biases: translation <= 4 %, rotation <= 8 % (the wall, whose bottom edge cuts the horizon
  // stratum)).
  for (const Config& c : configs()) {
    Frame frame(c.n);
    FdGradients fd = finite_differences(c, frame, 1e-3);
    double t_len = std::hypot(fd.t[0][0], fd.t[1][0]), r_len = std::hypot(fd.r[0][0], fd.r[1][0]);
    double t_proj = 0, r_proj = 0;
    const int seeds = 32;
    for (int s = 0; s < seeds; ++s) {
      auto g = gather(c.scene, c.p, frame, 32, 64, 100 + s);
      CacheRecord rec = make_record(c.p, frame, g, 1e-4f, default_options());
      Vec3 gt(rec.grad_t[0].x, rec.grad_t[1].x, rec.grad_t[2].x),
          gr(rec.grad_r[0].x, rec.grad_r[1].x, rec.grad_r[2].x);
      t_proj += (dot(gt, frame.s) * fd.t[0][0] + dot(gt, frame.t) * fd.t[1][0]) / t_len / seeds;
      r_proj += (dot(gr, frame.s) * fd.r[0][0] + dot(gr, frame.t) * fd.r[1][0]) / r_len / seeds;
    }
    EXPECT_NEAR(t_proj, t_len, 0.10 * t_len) << c.name;
    EXPECT_NEAR(r_proj, r_len, 0.10 * r_len) << c.name;
  }
}

TEST(IrradianceCacheGradients, InterpolationWithGradientsBeatsWithout) {
  // Two records, queries between them; error against the exact irradiance. With gradients
  // the RMS relative error must be at most half of that without.
  Config c = configs()[0];
  for (int shape = 0; shape < 3; ++shape) {
    // Flat: records at x = -0.25, 0.25 on the plane z = 0. Curved: on a cylinder of radius R
    // about the y axis (p = R (sin u, 0, cos u - 1), n = (sin u, 0, cos u)): R = 1 with
    // u = +-0.15 (translation and rotation), R = 0.2 with u = +-0.15 (mostly rotation).
    const double R = shape == 1 ? 1.0 : 0.2;
    const char* name = shape == 0 ? "flat" : shape == 1 ? "cylinder R = 1" : "cylinder R = 0.2";
    auto point = [&](double u, double y) {
      return shape ? Vec3(float(R * std::sin(u)), float(y), float(R * (std::cos(u) - 1)))
                   : Vec3(float(u), float(y), 0);
    };
    auto normal = [&](double u) {
      return shape ? Vec3(float(std::sin(u)), 0, float(std::cos(u))) : Vec3(0, 0, 1);
    };
    const double u0 = shape == 0 ? 0.25 : 0.15;
    std::vector<CacheRecord> recs;
    for (double u : {-u0, u0}) {
      Frame frame(normal(u));
      auto g = gather(c.scene, point(u, 0), frame, 64, 256, 5);
      CacheRecord rec = make_record(point(u, 0), frame, g, 1e-3f, default_options());
      rec.r = 1.0f;  // so that both records cover the whole segment
      recs.push_back(rec);
    }
    double err2[2] = {0, 0};
    int queries = 0;
    for (int with = 0; with < 2; ++with) {
      CacheOptions o = default_options();
      o.accuracy = 0.8f;
      o.gradients = with;
      o.neighbor_clamping = false;
      IrradianceCache cache(unit_bounds(-2, 2), o);
      cache.insert(recs);
      queries = 0;
      for (double u = -u0; u <= u0 + 1e-9; u += u0 / 10)
        for (double y : {-0.1, 0.0, 0.1}) {
          Vec3 p = point(u, y), n = normal(u);
          auto e = cache.interpolate(p, n);
          ASSERT_TRUE(e.has_value());
          double exact = exact_e(c.scene, d3(p), d3(n), 0);
          err2[with] += sqr(float((e->x - exact) / exact));
          ++queries;
        }
    }
    double rms_without = std::sqrt(err2[0] / queries), rms_with = std::sqrt(err2[1] / queries);
    EXPECT_LT(rms_with, 0.5 * rms_without) << name << ": " << rms_with << " vs " << rms_without;
    EXPECT_GT(rms_without, 0.01) << "the field must vary enough for the test to mean something";
  }
}

// ---------------------------------------------------------------------------------------
// Octree against a brute-force scan

// Independent brute-force implementation of the interpolation rule (the test's own copy).
std::optional<Color> brute_force(const std::vector<CacheRecord>& recs, Vec3 p, Vec3 n,
                                 const CacheOptions& o) {
  n = normalize(n);
  double sum[3] = {0, 0, 0}, wsum = 0;
  for (const CacheRecord& r : recs) {
    double ndot = dot(n, r.n);
    if (ndot <= 0) continue;
    Vec3 d = p - r.p;
    double dist = length(d);
    double err = dist / r.r + std::sqrt(std::max(0.0, 1 - ndot));
    if (!(err < o.accuracy)) continue;
    double scale = std::max(max_component(vabs(p)), max_component(vabs(r.p)));
    if (dot(d, n + r.n) * 0.5 < -(0.01 * dist + 1e-6 * scale)) continue;
    double w = 1 / std::max(err, 1e-6);
    Vec3 c = cross(r.n, n);
    for (int ch = 0; ch < 3; ++ch) {
      double e = r.e[ch];
      if (o.gradients)
        for (int i = 0; i < 3; ++i) e += c[i] * r.grad_r[i][ch] + d[i] * r.grad_t[i][ch];
      sum[ch] += w * std::max(e, 0.0);
    }
    wsum += w;
  }
  if (wsum <= 0) return std::nullopt;
  return Color(float(sum[0] / wsum), float(sum[1] / wsum), float(sum[2] / wsum));
}

Vec3 random_normal(Pcg32& rng) {
  // Mostly one of six axis directions, slightly perturbed, so that many records agree.
  static const Vec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  Vec3 a = axes[rng.bounded(6)];
  Vec3 jitter(rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f);
  return normalize(a + 0.3f * jitter);
}

std::vector<CacheRecord> random_records(Pcg32& rng, int count, float lo, float hi) {
  std::vector<CacheRecord> out;
  for (int i = 0; i < count; ++i) {
    CacheRecord r;
    bool outside = rng.next_float() < 0.05f;
    float span = outside ? 1.6f * (hi - lo) : hi - lo;
    float base = outside ? lo - 0.3f * (hi - lo) : lo;
    r.p = Vec3(base + span * rng.next_float(), base + span * rng.next_float(),
               base + span * rng.next_float());
    r.n = random_normal(rng);
    r.r = 0.05f * std::pow(60.0f, rng.next_float());  // log-uniform in [0.05, 3]
    r.e = Color(1 + 3 * rng.next_float(), 1 + 3 * rng.next_float(), 1 + 3 * rng.next_float());
    for (int a = 0; a < 3; ++a) {
      r.grad_t[a] =
          Color(rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f);
      r.grad_r[a] =
          Color(rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() - 0.5f);
    }
    out.push_back(r);
  }
  return out;
}

// A query near a record: in its tangent plane within 1.2 a r, slightly above it (so the
// record is not "in front"), normal perturbed by ~0.05.
void near_query(Pcg32& rng, const CacheRecord& r, float a, Vec3& p, Vec3& n) {
  Frame f(r.n);
  float rad = 1.2f * a * r.r * std::sqrt(rng.next_float()), phi = 2 * kPi * rng.next_float();
  p = r.p + rad * (std::cos(phi) * f.s + std::sin(phi) * f.t) +
      (0.02f * a * r.r * rng.next_float()) * r.n;
  n = normalize(r.n + 0.05f * Vec3(rng.next_float() - 0.5f, rng.next_float() - 0.5f,
                                   rng.next_float() - 0.5f));
}

bool close(Color a, Color b, double rel) {
  for (int ch = 0; ch < 3; ++ch)
    if (std::fabs(a[ch] - b[ch]) > rel * std::max(std::fabs(a[ch]), std::fabs(b[ch])) + 1e-6)
      return false;
  return true;
}

TEST(IrradianceCacheOctree, MatchesBruteForce) {
  // 4000 random records (5 % outside the bounds) inserted in batches of 250, 4000 random
  // queries, for three accuracies, with and without neighbour clamping. Octree and scan
  // must agree on coverage exactly and on the value within 1e-5 (summation order); the test's
  // independent brute force within 1e-4.
  for (float a : {0.2f, 0.6f, 2.0f}) {
    for (bool clamping : {false, true}) {
      CacheOptions o = default_options();
      o.accuracy = a;
      o.neighbor_clamping = clamping;
      Pcg32 rng(1234, static_cast<uint64_t>(a * 10) + clamping);
      IrradianceCache cache(unit_bounds(0, 10), o);
      auto recs = random_records(rng, 4000, 0, 10);
      for (size_t i = 0; i < recs.size(); i += 250) cache.insert(std::span(recs).subspan(i, 250));
      ASSERT_EQ(cache.size(), recs.size());
      std::vector<CacheRecord> stored(cache.records().begin(), cache.records().end());
      // Radii: the sequential clamping rule computed by brute force over all earlier records
      // (bit-identical), and the triangle inequality holds for every pair.
      std::vector<float> radii;
      for (size_t k = 0; k < recs.size(); ++k) {
        float rk = recs[k].r;
        if (clamping) {
          for (size_t j = 0; j < k; ++j)
            rk = std::min(rk, radii[j] + length(recs[k].p - recs[j].p));
          for (size_t j = 0; j < k; ++j)
            radii[j] = std::min(radii[j], rk + length(recs[k].p - recs[j].p));
        }
        radii.push_back(rk);
      }
      int radius_mismatches = 0, triangle_violations = 0, shrunk = 0;
      for (size_t k = 0; k < recs.size(); ++k) {
        radius_mismatches += stored[k].r != radii[k];
        shrunk += stored[k].r < recs[k].r;
        if (clamping)
          for (size_t j = 0; j < recs.size(); ++j)
            triangle_violations +=
                stored[k].r > (stored[j].r + length(stored[k].p - stored[j].p)) * (1 + 1e-6f);
      }
      EXPECT_EQ(radius_mismatches, 0) << "a = " << a << " clamping " << clamping;
      EXPECT_EQ(triangle_violations, 0) << "a = " << a;
      if (clamping) {
        EXPECT_GT(shrunk, 1000)
            << "clamping must act on many records for the test to mean something";
      }
      int covered = 0, mismatches = 0, independent_mismatches = 0;
      const int queries = 4000;
      for (int q = 0; q < queries; ++q) {
        // Queries near records (most of them covered) and anywhere (some outside the bounds).
        Vec3 p, n;
        if (q % 2 == 0) {
          near_query(rng, stored[rng.bounded(static_cast<uint32_t>(stored.size()))], a, p, n);
        } else {
          p = Vec3(-3 + 16 * rng.next_float(), -3 + 16 * rng.next_float(),
                   -3 + 16 * rng.next_float());
          n = random_normal(rng);
        }
        auto tree = cache.interpolate(p, n);
        auto scan = cache.interpolate_scan(p, n);
        auto own = brute_force(stored, p, n, o);
        EXPECT_EQ(cache.covered(p, n), tree.has_value());
        if (tree.has_value() != scan.has_value() || (tree && !close(*tree, *scan, 1e-5)))
          ++mismatches;
        if (tree.has_value() != own.has_value() || (tree && !close(*tree, *own, 1e-4)))
          ++independent_mismatches;
        covered += tree.has_value();
      }
      EXPECT_EQ(mismatches, 0) << "a = " << a << " clamping " << clamping;
      EXPECT_EQ(independent_mismatches, 0) << "a = " << a << " clamping " << clamping;
      EXPECT_GT(covered, queries / 4) << "too few covered queries to test anything";
      EXPECT_LT(covered, queries) << "some queries must be uncovered";
    }
  }
}

TEST(IrradianceCacheOctree, OutsideBoundsAndHugeRecords) {
  IrradianceCache cache(unit_bounds(0, 1), default_options());
  CacheRecord far = simple_record(Vec3(50, 50, 50), Vec3(0, 0, 1), Color(2.0f), 1.0f);
  CacheRecord huge = simple_record(Vec3(0.5f, 0.5f, 0.5f), Vec3(0, 0, 1), Color(3.0f), 1e3f);
  CacheRecord tiny = simple_record(Vec3(0.25f, 0.25f, 0.25f), Vec3(0, 0, 1), Color(4.0f), 1e-9f);
  CacheRecord recs[3] = {far, huge, tiny};
  CacheOptions o = default_options();
  o.neighbor_clamping = false;
  IrradianceCache c2(unit_bounds(0, 1), o);
  c2.insert(recs);
  EXPECT_TRUE(c2.covered(Vec3(50.05f, 50, 50), Vec3(0, 0, 1)));
  EXPECT_TRUE(
      c2.covered(Vec3(150, 0.5f, 0.5f), Vec3(0, 0, 1)));  // the huge one reaches far (a r = 200)
  EXPECT_FALSE(c2.covered(Vec3(250, 0.5f, 0.5f), Vec3(0, 0, 1)));
  auto e = c2.interpolate(tiny.p, tiny.n);
  ASSERT_TRUE(e.has_value());  // tiny (weight capped at 1e6) dominates huge (weight ~2300) there
  EXPECT_NEAR(e->x, 4.0, 0.01);
  EXPECT_FALSE(cache.covered(Vec3(0.5f), Vec3(0, 0, 1)));
}

// ---------------------------------------------------------------------------------------
// Neighbour clamping

TEST(IrradianceCacheClamping, BigRecordShrinksNextToSmallOne) {
  CacheRecord big = simple_record(Vec3(0, 0, 0), Vec3(0, 0, 1), Color(1.0f), 10.0f);
  CacheRecord small = simple_record(Vec3(2, 0, 0), Vec3(0, 0, 1), Color(2.0f), 1.0f);
  CacheRecord far = simple_record(Vec3(0, 40, 0), Vec3(0, 0, 1), Color(3.0f), 5.0f);
  for (int order = 0; order < 2; ++order) {
    CacheOptions o = default_options();
    o.accuracy = 0.5f;
    IrradianceCache cache(unit_bounds(-50, 50), o);
    std::vector<CacheRecord> recs =
        order ? std::vector{small, big, far} : std::vector{big, small, far};
    cache.insert(recs);
    auto r = cache.records();
    const CacheRecord& b = r[order ? 1 : 0];
    const CacheRecord& s = r[order ? 0 : 1];
    // r_big = min(10, r_small + |p_big - p_small|) = 1 + 2 = 3 whichever came first; the small
    // one keeps min(1, 3 + 2) = 1; the far one (40 away, beyond reach) keeps 5.
    EXPECT_FLOAT_EQ(b.r, 3.0f) << order;
    EXPECT_FLOAT_EQ(s.r, 1.0f) << order;
    EXPECT_FLOAT_EQ(r[2].r, 5.0f) << order;
    // Lookups use the new radius: at 2.5 from the big record (old reach 5, new 1.5) on the
    // side away from the small one, nothing is usable; octree and scan agree everywhere.
    EXPECT_FALSE(cache.covered(Vec3(-2.5f, 0, 0), Vec3(0, 0, 1)));
    EXPECT_TRUE(cache.covered(Vec3(-1.4f, 0, 0), Vec3(0, 0, 1)));
    for (float x = -6; x <= 6; x += 0.25f) {
      auto t = cache.interpolate(Vec3(x, 0.3f, 0), Vec3(0, 0, 1));
      auto s2 = cache.interpolate_scan(Vec3(x, 0.3f, 0), Vec3(0, 0, 1));
      ASSERT_EQ(t.has_value(), s2.has_value()) << x;
      if (t) {
        EXPECT_TRUE(close(*t, *s2, 1e-6)) << x;
      }
    }
  }
  // Off: radii untouched.
  CacheOptions off = default_options();
  off.neighbor_clamping = false;
  IrradianceCache cache(unit_bounds(-50, 50), off);
  CacheRecord two[2] = {big, small};
  cache.insert(two);
  EXPECT_FLOAT_EQ(cache.records()[0].r, 10.0f);
  // A chain: each new record bounds all earlier ones by the triangle inequality.
  CacheOptions on = default_options();
  IrradianceCache chain(unit_bounds(-50, 50), on);
  std::vector<CacheRecord> line;
  for (int i = 0; i < 6; ++i)
    line.push_back(
        simple_record(Vec3(float(i), 0, 0), Vec3(0, 0, 1), Color(1.0f), i == 5 ? 0.1f : 20.0f));
  chain.insert(line);
  for (int i = 0; i < 6; ++i)
    EXPECT_FLOAT_EQ(chain.records()[i].r, i == 5 ? 0.1f : 0.1f + (5 - i)) << i;
  for (size_t i = 0; i < 6; ++i)
    for (size_t j = 0; j < 6; ++j)
      EXPECT_LE(chain.records()[i].r,
                chain.records()[j].r + length(chain.records()[i].p - chain.records()[j].p) + 1e-5f);
}

// ---------------------------------------------------------------------------------------
// Determinism and concurrency

TEST(IrradianceCacheDeterminism, SameOrderSameCacheAnyBatching) {
  Pcg32 rng(99);
  auto recs = random_records(rng, 2000, 0, 10);
  IrradianceCache one(unit_bounds(0, 10), default_options()),
      many(unit_bounds(0, 10), default_options());
  one.insert(recs);
  for (size_t i = 0; i < recs.size(); i += 37)
    many.insert(std::span(recs).subspan(i, std::min<size_t>(37, recs.size() - i)));
  ASSERT_EQ(one.size(), many.size());
  for (size_t i = 0; i < one.size(); ++i) EXPECT_EQ(one.records()[i].r, many.records()[i].r);
  std::vector<Vec3> qp;
  std::vector<Vec3> qn;
  for (int q = 0; q < 3000; ++q) {
    Vec3 p, n;
    near_query(rng, one.records()[rng.bounded(2000)], one.options().accuracy, p, n);
    qp.push_back(p);
    qn.push_back(n);
  }
  // Parallel lookups (TBB) give bit-identical answers to serial ones.
  std::vector<std::optional<Color>> serial(qp.size()), parallel(qp.size());
  for (size_t i = 0; i < qp.size(); ++i) serial[i] = one.interpolate(qp[i], qn[i]);
  tbb::parallel_for(size_t(0), qp.size(),
                    [&](size_t i) { parallel[i] = many.interpolate(qp[i], qn[i]); });
  int covered = 0;
  for (size_t i = 0; i < qp.size(); ++i) {
    ASSERT_EQ(serial[i].has_value(), parallel[i].has_value());
    if (serial[i]) {
      EXPECT_EQ(*serial[i], *parallel[i]);
    }
    covered += serial[i].has_value();
  }
  EXPECT_GT(covered, 100);
  // Copies are independent and equal.
  IrradianceCache copy = one;
  EXPECT_EQ(copy.interpolate(qp[0], qn[0]).has_value(), serial[0].has_value());
}

// ---------------------------------------------------------------------------------------
// Hard cases

TEST(IrradianceCacheHard, EmptyCache) {
  IrradianceCache cache(unit_bounds(), default_options());
  EXPECT_FALSE(cache.interpolate(Vec3(0.0f), Vec3(0, 0, 1)).has_value());
  EXPECT_FALSE(cache.covered(Vec3(0.0f), Vec3(0, 0, 1)));
  EXPECT_FALSE(cache.interpolate_scan(Vec3(0.0f), Vec3(0, 0, 1)).has_value());
  IrradianceCache no_bounds{Bounds{}};  // empty bounds still work
  CacheRecord rec = simple_record(Vec3(3, 4, 5), Vec3(0, 1, 0), Color(1.0f), 1.0f);
  no_bounds.insert(std::span(&rec, 1));
  EXPECT_TRUE(no_bounds.covered(Vec3(3.1f, 4, 5), Vec3(0, 1, 0)));
  EXPECT_FALSE(no_bounds.covered(Vec3(3.1f, 4, 5), Vec3(0, 0, 0)));  // zero query normal
  EXPECT_FALSE(no_bounds.interpolate(Vec3(3.1f, 4, 5), Vec3(std::nanf(""), 0, 1)).has_value());
}

TEST(IrradianceCacheHard, ZeroAndInfiniteDistances) {
  Frame frame(Vec3(0, 0, 1));
  auto white = [](Vec3) { return Color(1.0f); };
  int i = 0;
  // Zero distances (and a few NaN / negative / inf): finite record, radius at the min clamp.
  auto g = field_gather(
      8, 16, 3, frame, [&](Vec3 w) { return Color(w.x > 0 ? 5.0f : 1.0f); },
      [&](Vec3) {
        ++i;
        return i % 4 == 0 ? 0.0f : i % 4 == 1 ? std::nanf("") : i % 4 == 2 ? -1.0f : kInf;
      });
  CacheRecord rec = make_record(Vec3(0.0f), frame, g, 0.01f, default_options());
  EXPECT_FLOAT_EQ(rec.r, 0.015f);
  EXPECT_TRUE(is_finite(rec.e));
  for (int a = 0; a < 3; ++a) {
    EXPECT_TRUE(is_finite(rec.grad_t[a])) << "translation gradient " << a;
    EXPECT_TRUE(is_finite(rec.grad_r[a])) << "rotation gradient " << a;
  }
  // Without a footprint: zero distances give a tiny positive radius, gradients finite.
  for (float fp : {0.0f, -1.0f, kInf, std::nanf("")}) {
    CacheRecord r0 = make_record(Vec3(0.0f), frame, g, fp, default_options());
    EXPECT_GT(r0.r, 0) << fp;
    for (int a = 0; a < 3; ++a)
      EXPECT_TRUE(is_finite(r0.grad_t[a]) && is_finite(r0.grad_r[a])) << fp;
  }
  // All misses: the max clamp; without a footprint, an infinite radius that still works.
  auto sky = field_gather(8, 16, 3, frame, white, [](Vec3) { return kInf; });
  EXPECT_FLOAT_EQ(make_record(Vec3(0.0f), frame, sky, 0.01f, default_options()).r, 0.2f);
  CacheRecord open = make_record(Vec3(0.0f), frame, sky, 0.0f, default_options());
  EXPECT_EQ(open.r, kInf);
  IrradianceCache cache(unit_bounds(), default_options());
  cache.insert(std::span(&open, 1));
  auto e = cache.interpolate(Vec3(100, 0, 0), Vec3(0, 0, 1));
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->x, kPiD, 1e-5);
  // Neighbour clamping with the infinite record: a finite neighbour bounds it.
  CacheRecord fin = simple_record(Vec3(1, 0, 0), Vec3(0, 0, 1), Color(1.0f), 0.5f);
  cache.insert(std::span(&fin, 1));
  EXPECT_FLOAT_EQ(cache.records()[0].r, 1.5f);
  // Bad records: non-finite position or zero normal throw; non-finite values are sanitised.
  CacheRecord bad = simple_record(Vec3(std::nanf(""), 0, 0), Vec3(0, 0, 1), Color(1.0f), 1.0f);
  EXPECT_THROW(cache.insert(std::span(&bad, 1)), std::invalid_argument);
  bad = simple_record(Vec3(0.0f), Vec3(0.0f), Color(1.0f), 1.0f);
  EXPECT_THROW(cache.insert(std::span(&bad, 1)), std::invalid_argument);
  CacheRecord mixed[2] = {fin, bad};  // a bad record anywhere in a batch: nothing inserted
  EXPECT_THROW(cache.insert(mixed), std::invalid_argument);
  EXPECT_EQ(cache.size(), 2u);
  bad = simple_record(Vec3(0.0f), Vec3(0, 0, 5), Color(std::nanf(""), kInf, -1), std::nanf(""));
  bad.grad_t[0] = Color(kInf, 0, 0);
  IrradianceCache c3(unit_bounds(), default_options());
  c3.insert(std::span(&bad, 1));
  EXPECT_TRUE(is_finite(c3.records()[0].e));
  EXPECT_GT(c3.records()[0].r, 0);
  EXPECT_FLOAT_EQ(length(c3.records()[0].n), 1.0f);
  auto e3 = c3.interpolate(Vec3(0.0f), Vec3(0, 0, 1));
  ASSERT_TRUE(e3.has_value());
  EXPECT_TRUE(is_finite(*e3));
  // Bad gathers throw.
  HemisphereGather wrong = sky;
  wrong.radiance.pop_back();
  EXPECT_THROW(make_record(Vec3(0.0f), frame, wrong, 0.01f, default_options()),
               std::invalid_argument);
  HemisphereGather empty;
  EXPECT_THROW(make_record(Vec3(0.0f), frame, empty, 0.01f, default_options()),
               std::invalid_argument);
}

TEST(IrradianceCacheHard, GrazingAndDegenerateGathers) {
  // Gathers whose every direction grazes the horizon, huge radiance, 1 x 1 and 1 x N gathers:
  // always finite, non-negative irradiance.
  Frame frame(normalize(Vec3(1, -2, 0.5f)));
  for (auto [m, n] :
       {std::pair{1, 1}, std::pair{1, 8}, std::pair{8, 1}, std::pair{2, 2}, std::pair{64, 3}}) {
    std::vector<Vec2> jitter(static_cast<size_t>(m) * n, Vec2{0x1.fffffep-1f, 0.5f});
    HemisphereGather g;
    g.m = m;
    g.n = n;
    g.local_dirs = stratified_gather_directions(m, n, jitter);
    Pcg32 rng(m * 100 + n);
    for (int i = 0; i < m * n; ++i) {
      g.radiance.push_back(Color(1e30f * rng.next_float(), rng.next_float(), 0));
      g.distance.push_back(rng.next_float() < 0.3f ? kInf : 1e-20f + rng.next_float());
    }
    CacheRecord rec = make_record(Vec3(1e4f, -1e4f, 3), frame, g, 1e-3f, default_options());
    EXPECT_TRUE(is_finite(rec.e)) << m << "x" << n;
    EXPECT_GE(min_component(rec.e), 0);
    for (int a = 0; a < 3; ++a) {
      EXPECT_TRUE(is_finite(rec.grad_t[a])) << "translation gradient " << a;
      EXPECT_TRUE(is_finite(rec.grad_r[a])) << "rotation gradient " << a;
    }
    IrradianceCache cache(unit_bounds(), default_options());
    cache.insert(std::span(&rec, 1));
    // Grazing queries: normals nearly perpendicular to the record's; finite or rejected.
    for (float eps : {0.0f, 1e-6f, 1e-3f, 0.1f}) {
      Vec3 q = normalize(frame.s + eps * frame.n);
      auto e = cache.interpolate(rec.p + 1e-3f * frame.t, q);
      if (e) {
        EXPECT_TRUE(is_finite(*e));
      }
      EXPECT_FALSE(cache.covered(rec.p, q)) << eps;  // default accuracy rejects them all
    }
    auto e = cache.interpolate(rec.p, frame.n);
    ASSERT_TRUE(e.has_value());
    EXPECT_TRUE(is_finite(*e));
  }
}

}  // namespace
}  // namespace caustic
