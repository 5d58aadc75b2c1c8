// Tests of photon/photon_map.h and photon/density.h. Photons are generated here (no shooting
// pass): uniform and clustered point sets, a point light over a plane, uniform planes, a
// floor-and-wall corner. Inputs come from fixed seeds, so each outcome is deterministic;
// significance levels and tolerances are stated per test.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include "core/rng.h"
#include "core/warp.h"
#include "photon/density.h"
#include "photon/photon_map.h"
#include "stats.h"

// Allocation counter for the steady-state test: counts operator new on the threads that
// set g_count_allocations.
namespace {
std::atomic<long> g_allocations{0};
thread_local bool g_count_allocations = false;
}  // namespace
// GCC 12 flags free() on memory from a replaced operator new as mismatched: a false positive.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (g_count_allocations) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace caustic {
namespace {

using test::mean_var;
using test::sidak;
using test::z_two_sided_p;

Photon make_photon(Vec3 pos, Color power, Vec3 incoming, Vec3 normal, uint8_t flags = 0) {
  Photon p;
  p.position = pos;
  p.power = power;
  p.direction = Oct16::encode(normalize(incoming));
  p.set_normal(normalize(normal));
  p.flags = flags;
  return p;
}

// ---------------------------------------------------------------- queries vs brute force

std::vector<Photon> uniform_cube(size_t n, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i)
    v.push_back(make_photon({rng.next_float(), rng.next_float(), rng.next_float()}, Color(1.0f),
                            {0, 0, 1}, {0, 0, 1}));
  return v;
}

/// Eight tight Gaussian blobs (sigma 0.005), 10% exact duplicates of earlier points and
/// five stacks of 30 identical points: many exact distance ties.
std::vector<Photon> clustered(size_t n, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<Vec3> centers;
  for (int c = 0; c < 8; ++c)
    centers.push_back({rng.next_float(), rng.next_float(), rng.next_float()});
  auto gauss = [&] {
    float u1 = std::max(rng.next_float(), 1e-7f), u2 = rng.next_float();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  };
  std::vector<Photon> v;
  while (v.size() < n) {
    float u = rng.next_float();
    Vec3 p;
    if (u < 0.1f && !v.empty()) {
      p = v[rng.bounded(static_cast<uint32_t>(v.size()))].position;
    } else {
      Vec3 c = centers[rng.bounded(8)];
      p = c + Vec3(gauss(), gauss(), gauss()) * 0.005f;
    }
    v.push_back(make_photon(p, Color(1.0f), {0, 0, 1}, {0, 0, 1}));
  }
  for (int s = 0; s < 5; ++s) {
    Vec3 p = centers[s] + Vec3(0.01f, 0, 0);
    for (int i = 0; i < 30; ++i) v.push_back(make_photon(p, Color(1.0f), {0, 0, 1}, {0, 0, 1}));
  }
  return v;
}

struct BruteEntry {
  float d2;
  uint32_t i;
};
std::vector<BruteEntry> brute_all(const PhotonMap& map, Vec3 q) {
  std::vector<BruteEntry> all;
  for (size_t i = 0; i < map.size(); ++i)
    all.push_back({distance2(q, map[i].position), static_cast<uint32_t>(i)});
  std::sort(all.begin(), all.end(),
            [](auto& a, auto& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.i < b.i); });
  return all;
}

/// kNN result == brute force: same count, same (squared) distance sequence, distances equal
/// distance2() exactly, unique indices, and every photon strictly closer than the k-th
/// distance is present (photons tied at the k-th distance are interchangeable).
void expect_knn_exact(const PhotonMap& map, std::span<const Neighbor> got, Vec3 q, size_t k,
                      float max_r) {
  std::vector<BruteEntry> all = brute_all(map, q);
  float lim = max_r * max_r;
  size_t within = 0;
  while (within < all.size() && all[within].d2 <= lim) ++within;
  size_t expected = std::min(k, within);
  ASSERT_EQ(got.size(), expected) << "k=" << k << " r=" << max_r;
  if (expected == 0) return;
  std::vector<uint32_t> idx;
  for (size_t j = 0; j < got.size(); ++j) {
    ASSERT_EQ(got[j].dist2, all[j].d2) << "rank " << j;
    ASSERT_EQ(got[j].dist2, distance2(q, map[got[j].index].position));
    if (j) {
      ASSERT_LE(got[j - 1].dist2, got[j].dist2);
    }
    idx.push_back(got[j].index);
  }
  std::sort(idx.begin(), idx.end());
  ASSERT_TRUE(std::adjacent_find(idx.begin(), idx.end()) == idx.end()) << "duplicate index";
  float kth = got.back().dist2;
  for (size_t j = 0; j < expected; ++j)
    if (all[j].d2 < kth) {
      ASSERT_TRUE(std::binary_search(idx.begin(), idx.end(), all[j].i));
    }
}

void expect_radius_exact(const PhotonMap& map, std::span<const Neighbor> got, Vec3 q, float r) {
  std::vector<BruteEntry> all = brute_all(map, q);
  std::vector<uint32_t> want, have;
  for (auto& e : all)
    if (e.d2 <= r * r) want.push_back(e.i);
  for (size_t j = 0; j < got.size(); ++j) {
    have.push_back(got[j].index);
    ASSERT_EQ(got[j].dist2, distance2(q, map[got[j].index].position));
    if (j) {
      ASSERT_LE(got[j - 1].dist2, got[j].dist2);
    }
  }
  std::sort(want.begin(), want.end());
  std::sort(have.begin(), have.end());
  ASSERT_EQ(have, want) << "r=" << r;
}

void check_queries(const PhotonMap& map, uint64_t seed) {
  Pcg32 rng(seed);
  PhotonQuery query;
  for (int t = 0; t < 150; ++t) {
    Vec3 q;
    if (t % 3 == 0)
      q = map[rng.bounded(static_cast<uint32_t>(map.size()))].position;  // exactly on a photon
    else
      q = Vec3(rng.next_float(), rng.next_float(), rng.next_float()) * 1.4f -
          Vec3(0.2f);  // some outside
    for (size_t k : {1, 7, 50, 200}) {
      for (float r : {kInf, 0.03f}) {
        auto got = query.knn(map, q, k, r);
        expect_knn_exact(map, got, q, k, r);
        if (::testing::Test::HasFatalFailure()) return;
      }
    }
    for (float r : {0.0f, 0.01f, 0.05f, 0.15f}) {
      expect_radius_exact(map, query.radius(map, q, r), q, r);
      if (::testing::Test::HasFatalFailure()) return;
    }
    if (t % 3 == 0) {
      auto nn = query.knn(map, q, 1);
      ASSERT_EQ(nn.size(), 1u);
      EXPECT_EQ(nn[0].dist2, 0.0f);
    }
  }
}

TEST(PhotonMapQuery, UniformCubeMatchesBruteForce) {
  PhotonMap map(uniform_cube(20000, 1));
  check_queries(map, 11);
}

TEST(PhotonMapQuery, ClusteredWithDuplicatesMatchesBruteForce) {
  PhotonMap map(clustered(20000, 2));
  check_queries(map, 12);
}

TEST(PhotonMapQuery, EveryIndexVariantMatchesBruteForce) {
  // The benchmark's single-tree alternatives are exact too (leaf sizes, position copy or
  // not, Morton sort and leaf order or not). Not PhotonIndexKind::RandomTree: FLANN 1.9.2's
  // KDTreeIndex "exact" search adds a split axis' distance to the lower bound again when that axis
  // was split above, so it prunes branches holding true neighbours (seen here: wrong radius sets
  // and kNN ranks).
  std::vector<PhotonMapOptions> variants = {
      {PhotonIndexKind::SingleTree, 1, true, true, true},
      {PhotonIndexKind::SingleTree, 32, false, false, false},
      {PhotonIndexKind::SingleTree, 8, true, true, false},
      {PhotonIndexKind::SingleTree, 64, false, true, true},
  };
  for (const auto& o : variants) {
    SCOPED_TRACE(::testing::Message()
                 << "kind " << int(o.kind) << " leaf " << o.leaf_size << " reorder " << o.reorder);
    PhotonMap map(clustered(5000, 3), o);
    Pcg32 rng(5);
    PhotonQuery query;
    for (int t = 0; t < 40; ++t) {
      Vec3 q(rng.next_float(), rng.next_float(), rng.next_float());
      expect_knn_exact(map, query.knn(map, q, 30, 0.1f), q, 30, 0.1f);
      expect_radius_exact(map, query.radius(map, q, 0.05f), q, 0.05f);
      if (HasFatalFailure()) return;
    }
  }
}

// ---------------------------------------------------------------- point light over a plane

/// N photons emitted uniformly over the sphere from a point light of intensity I at height
/// h above the plane z = 0; the downward ones land on the plane with power 4 pi I / N.
std::vector<Photon> point_light_plane(size_t n, uint64_t seed, float intensity = 1, float h = 1) {
  Pcg32 rng(seed, 77);
  std::vector<Photon> v;
  float power = 4 * kPi * intensity / static_cast<float>(n);
  for (size_t i = 0; i < n; ++i) {
    Vec3 d = warp::uniform_sphere(rng.next_2d());
    if (d.z >= 0) continue;
    float t = h / -d.z;
    v.push_back(
        make_photon({t * d.x, t * d.y, 0}, Color(power), -d, {0, 0, 1}, photon_flags::kDirect));
  }
  return v;
}
double point_light_irradiance(Vec3 x, double intensity = 1, double h = 1) {
  double r2 = x.x * x.x + x.y * x.y + h * h;
  return intensity * h / (r2 * std::sqrt(r2));  // I cos(theta) / r^2
}

std::vector<Vec3> plane_points() {
  std::vector<Vec3> pts;
  for (int i = 0; i < 8; ++i) {
    float rho = 0.25f * i, phi = 0.7f * i;
    pts.push_back({rho * std::cos(phi), rho * std::sin(phi), 0});
  }
  return pts;
}

// Consistency: relative RMSE of the irradiance estimate against E = I cos(theta) / r^2 over
// 8 points x 16 seeds, at N = 10k, 40k, 160k emitted photons. On a surface (2D) the kernel
// bias grows as r^2 ~ k / N and the variance as 1 / k; k ~ N^(2/3) balances them and both
// then scale as N^(-1/3): the predicted log-log slope of RMSE against N is -1/3. Asserted:
// fitted slope within 0.1 of -1/3 (the fit's sampling sd is about 0.03: ~3.3 sigma) and
// RMSE(10k) / RMSE(160k) > 1.8 (predicted 16^(1/3) = 2.52).
TEST(Density, PointLightIrradianceConvergesAtPredictedRate) {
  const size_t ns[3] = {10000, 40000, 160000};
  std::vector<double> log_n, log_e;
  double rmse[3];
  for (int level = 0; level < 3; ++level) {
    EstimateOptions o;
    o.k = static_cast<size_t>(std::lround(40 * std::pow(ns[level] / 10000.0, 2.0 / 3.0)));
    o.max_radius = 2;
    double se = 0;
    int count = 0;
    for (uint64_t seed = 0; seed < 16; ++seed) {
      PhotonMap map(point_light_plane(ns[level], 1000 + seed));
      PhotonQuery q;
      for (Vec3 x : plane_points()) {
        double e = point_light_irradiance(x);
        double est = irradiance_estimate(map, q, x, {0, 0, 1}, o).x;
        se += (est - e) * (est - e) / (e * e);
        ++count;
      }
    }
    rmse[level] = std::sqrt(se / count);
    log_n.push_back(std::log(static_cast<double>(ns[level])));
    log_e.push_back(std::log(rmse[level]));
    std::printf("N = %zu, k = %zu: relative RMSE %.4f\n", ns[level], o.k, rmse[level]);
  }
  double mx = (log_n[0] + log_n[1] + log_n[2]) / 3, my = (log_e[0] + log_e[1] + log_e[2]) / 3,
         sxy = 0, sxx = 0;
  for (int i = 0; i < 3; ++i) {
    sxy += (log_n[i] - mx) * (log_e[i] - my);
    sxx += (log_n[i] - mx) * (log_n[i] - mx);
  }
  double slope = sxy / sxx;
  std::printf("fitted slope %.3f (predicted -0.333)\n", slope);
  EXPECT_NEAR(slope, -1.0 / 3.0, 0.1);
  EXPECT_GT(rmse[0] / rmse[2], 1.8);
}

// ---------------------------------------------------------------- filters

double disc_integral(const EstimateOptions& o) {
  // mean of w over the unit disc = int_0^1 w(s) 2 s ds (midpoint rule, 200k steps)
  const int n = 200000;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    double s = (i + 0.5) / n;
    sum += filter_weight(o, static_cast<float>(s * s), 1.0f) * 2 * s / n;
  }
  return sum;
}

TEST(Density, FilterWeightsIntegrateToOneOverTheDisc) {
  EstimateOptions o;
  o.filter = Filter::Box;
  EXPECT_NEAR(disc_integral(o), 1.0, 1e-4);
  o.filter = Filter::Cone;
  for (float ck : {1.0f, 1.1f, 2.0f}) {
    o.cone_k = ck;
    EXPECT_NEAR(disc_integral(o), 1.0, 1e-4) << "cone k " << ck;
  }
  o.filter = Filter::Gaussian;
  EXPECT_NEAR(disc_integral(o), 1.0, 1e-4);
  // Jensen's published alpha = 0.918 integrates to 0.531, hence our own alpha.
  EXPECT_NEAR(disc_integral(o) * kJensenGaussianAlpha / gaussian_alpha(), 0.531, 1e-3);
  EXPECT_NEAR(gaussian_alpha(), 1.7284, 1e-3);
}

// Uniform density: photons of power Phi spread uniformly (N in area A) over a plane. The
// estimate at 1600 query points on a 0.1 grid (discs of radius ~0.04 or less: independent)
// has mean rho Phi for every filter and k. z-test on the mean, family of 6 (3 filters x
// k in {8, 50}) at alpha = 0.01 with the Sidak correction. The relative standard error is
// ~0.004 at k = 50: Jensen's classic estimator (all k photons over the k-th distance, bias
// k / (k - 1)) or Jensen's Gaussian alpha would fail.
TEST(Density, UniformDensityIsEstimatedWithoutBiasByEveryFilter) {
  const float half = 2.2f, density = 10000;
  const size_t n = static_cast<size_t>(4 * half * half * density);
  const float phi = 1e-3f;
  Pcg32 rng(31);
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i) {
    Vec3 p((rng.next_float() * 2 - 1) * half, (rng.next_float() * 2 - 1) * half, 0);
    Vec3 wi = warp::cosine_hemisphere(rng.next_2d());
    v.push_back(make_photon(p, Color(phi), wi.z > 1e-3f ? wi : Vec3(0, 0, 1), {0, 0, 1}));
  }
  PhotonMap map(std::move(v));
  const double truth = n / (4.0 * half * half) * phi;
  const double alpha = sidak(0.01, 6);
  PhotonQuery q;
  for (Filter f : {Filter::Box, Filter::Cone, Filter::Gaussian}) {
    for (size_t k : {8, 50}) {
      EstimateOptions o;
      o.filter = f;
      o.k = k;
      o.max_radius = 0.5f;
      std::vector<double> est;
      for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) {
          Vec3 x(-1.95f + 0.1f * i, -1.95f + 0.1f * j, 0);
          est.push_back(irradiance_estimate(map, q, x, {0, 0, 1}, o).x / truth);
        }
      auto mv = mean_var(est);
      double z = (mv.mean - 1) / mv.standard_error();
      double p = z_two_sided_p(z);
      std::printf("filter %d k %zu: mean/truth %.4f +- %.4f, p = %.3f\n", static_cast<int>(f), k,
                  mv.mean, mv.standard_error(), p);
      EXPECT_GT(p, alpha) << "filter " << static_cast<int>(f) << " k " << k;
    }
  }
}

// ---------------------------------------------------------------- rejection and flattening

std::vector<Photon> uniform_rect(Pcg32& rng, size_t n, Vec3 o, Vec3 e1, Vec3 e2, Vec3 normal,
                                 Vec3 wi, float phi) {
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i)
    v.push_back(
        make_photon(o + e1 * rng.next_float() + e2 * rng.next_float(), Color(phi), wi, normal));
  return v;
}

std::vector<Vec3> sorted_positions(const PhotonMap& map, std::span<const Neighbor> nb) {
  std::vector<Vec3> p;
  for (auto& n : nb) p.push_back(map[n.index].position);
  std::sort(p.begin(), p.end(), [](Vec3 a, Vec3 b) {
    return a.x < b.x || (a.x == b.x && (a.y < b.y || (a.y == b.y && a.z < b.z)));
  });
  return p;
}

// Corner: a floor (z = 0, x > 0) and a wall (x = 0, z > 0) with the same photon density;
// the light arrives from (1, 0.3, 1), above both. Near the corner the floor estimate must
// use floor photons only: it equals (to float rounding) the estimate on a floor-only map,
// with the same photon set. Deterministic; the naive estimate (no normal test, spherical
// search) is >30% higher at these points, so the test can fail.
TEST(Density, CornerFloorEstimateIgnoresWallPhotons) {
  Pcg32 rng(41);
  Vec3 wi = normalize(Vec3(1, 0.3f, 1));
  auto floor = uniform_rect(rng, 20000, {0, -1, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 1}, wi, 1e-3f);
  auto wall = uniform_rect(rng, 20000, {0, -1, 0}, {0, 0, 1}, {0, 2, 0}, {1, 0, 0}, wi, 1e-3f);
  std::vector<Photon> both = floor;
  both.insert(both.end(), wall.begin(), wall.end());
  PhotonMap map_both(both), map_floor(floor), map_wall(wall);
  PhotonQuery q1, q2;
  EstimateOptions o;
  o.k = 50;
  o.max_radius = 0.3f;
  EstimateOptions naive = o;
  naive.normal_threshold = -1;
  naive.flatten = 1;
  for (float x : {0.001f, 0.01f, 0.02f, 0.04f}) {
    for (float y : {-0.5f, 0.0f, 0.37f}) {
      Vec3 p(x, y, 0), n(0, 0, 1);
      Color a = irradiance_estimate(map_both, q1, p, n, o),
            b = irradiance_estimate(map_floor, q2, p, n, o);
      EXPECT_NEAR(a.x, b.x, 1e-5 * b.x) << x << " " << y;
      EXPECT_EQ(sorted_positions(map_both, gather_photons(map_both, q1, p, n, o).photons),
                sorted_positions(map_floor, gather_photons(map_floor, q2, p, n, o).photons));
      if (x <= 0.01f) {
        Color c = irradiance_estimate(map_both, q1, p, n, naive);
        EXPECT_GT(c.x, 1.3f * b.x) << "naive estimate should see the wall";
      }
      // and the same on the wall side
      Vec3 pw(0, y, x), nw(1, 0, 0);
      Color aw = irradiance_estimate(map_both, q1, pw, nw, o),
            bw = irradiance_estimate(map_wall, q2, pw, nw, o);
      EXPECT_NEAR(aw.x, bw.x, 1e-5 * bw.x);
    }
  }
}

// Flattening: two parallel planes 0.02 apart (a step), same normal and light direction, so
// only the disc metric can separate them (gather radius ~0.04 > 0.02). The lower-plane
// estimate equals the lower-plane-only estimate; with flatten = 1 (sphere) it is >20%
// higher. Deterministic.
TEST(Density, DiscFlatteningExcludesANearbyParallelSurface) {
  Pcg32 rng(43);
  Vec3 wi = normalize(Vec3(0.2f, 0.1f, 1));
  auto lower = uniform_rect(rng, 40000, {-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}, wi, 1e-3f);
  auto upper =
      uniform_rect(rng, 40000, {-1, -1, 0.02f}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}, wi, 1e-3f);
  std::vector<Photon> both = lower;
  both.insert(both.end(), upper.begin(), upper.end());
  PhotonMap map_both(both), map_lower(lower);
  PhotonQuery q;
  EstimateOptions o;
  o.k = 50;
  o.max_radius = 0.3f;
  EstimateOptions sphere = o;
  sphere.flatten = 1;
  Pcg32 qr(44);
  for (int i = 0; i < 30; ++i) {
    Vec3 p(qr.next_float() - 0.5f, qr.next_float() - 0.5f, 0), n(0, 0, 1);
    Color a = irradiance_estimate(map_both, q, p, n, o),
          b = irradiance_estimate(map_lower, q, p, n, o);
    EXPECT_NEAR(a.x, b.x, 1e-5 * b.x);
    for (auto& nb : gather_photons(map_both, q, p, n, o).photons)
      ASSERT_EQ(map_both[nb.index].position.z, 0.0f);
    EXPECT_GT(irradiance_estimate(map_both, q, p, n, sphere).x, 1.2f * b.x);
  }
}

// Photons that arrived from below (dot(incoming, n) <= 0) and, optionally, direct photons
// are not used: a map of such photons gives zero, and excluding kDirect on a map with
// direct and indirect photons equals the indirect-only estimate.
TEST(Density, BelowSurfaceAndDirectPhotonsAreRejected) {
  Pcg32 rng(45);
  auto below =
      uniform_rect(rng, 5000, {-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}, {0.3f, 0, -1}, 1e-3f);
  PhotonMap map_below(below);
  PhotonQuery q;
  EstimateOptions o;
  o.max_radius = 0.5f;
  EXPECT_EQ(irradiance_estimate(map_below, q, {0, 0, 0}, {0, 0, 1}, o).x, 0.0f);
  EXPECT_GT(irradiance_estimate(map_below, q, {0, 0, 0}, {0, 0, -1}, o).x, 0.0f);  // the other side

  auto direct =
      uniform_rect(rng, 20000, {-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}, {0, 0, 1}, 1e-3f);
  for (auto& p : direct) p.flags = photon_flags::kDirect;
  auto indirect =
      uniform_rect(rng, 5000, {-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}, {0, 1, 1}, 2e-3f);
  std::vector<Photon> all = direct;
  all.insert(all.end(), indirect.begin(), indirect.end());
  PhotonMap map_all(all), map_ind(indirect);
  o.exclude_direct = true;
  for (float x : {-0.3f, 0.0f, 0.41f}) {
    Color a = irradiance_estimate(map_all, q, {x, 0, 0}, {0, 0, 1}, o);
    Color b = irradiance_estimate(map_ind, q, {x, 0, 0}, {0, 0, 1}, o);
    EXPECT_NEAR(a.x, b.x, 1e-5 * b.x);
  }
}

// Radiance estimate of a Lambertian surface = albedo / pi x irradiance estimate (same
// photons; f_r = eval / cos). Deterministic, relative 1e-5.
TEST(Density, LambertianRadianceIsAlbedoOverPiTimesIrradiance) {
  PhotonMap map(point_light_plane(50000, 3));
  PhotonQuery q;
  EstimateOptions o;
  o.max_radius = 1;
  Bsdf bsdf;
  bsdf.color = Color(0.5f, 0.25f, 0.8f);
  Frame frame(Vec3(0, 0, 1));
  for (Vec3 x : plane_points()) {
    Color e = irradiance_estimate(map, q, x, {0, 0, 1}, o);
    Color l =
        radiance_estimate(map, q, x, {0, 0, 1}, normalize(Vec3(0.3f, 0.2f, 1)), bsdf, frame, o);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(l[c], bsdf.color[c] * kInvPi * e[c], 1e-5 * e[c]);
  }
}

// ---------------------------------------------------------------- radiance photons

TEST(RadiancePhotons, LookupAgreesWithDirectEstimate) {
  PhotonMap global(point_light_plane(100000, 5));
  EstimateOptions o;
  o.k = 64;
  o.max_radius = 1;
  RadiancePhotons rp = RadiancePhotons::build(global, 0.25f, o);
  EXPECT_NEAR(static_cast<double>(rp.size()), 0.25 * global.size(), 1.0);
  PhotonQuery q;
  // At a radiance photon: exactly its precomputed irradiance, equal to a fresh estimate.
  for (size_t i = 0; i < rp.size(); i += 97) {
    const Photon& p = rp.map()[i];
    const std::optional<Color> l = rp.lookup(p.position, {0, 0, 1});
    ASSERT_TRUE(l.has_value());
    EXPECT_EQ(l->x, rp.irradiance(i).x);
    EXPECT_NEAR(l->x, irradiance_estimate(global, q, p.position, {0, 0, 1}, o).x, 1e-6 * l->x);
  }
  // Elsewhere: close to the direct estimate, and as accurate against the analytic E. The
  // nearest radiance photon lies ~0.01 away while the gather radius is ~0.05, so the two
  // discs share ~75% of their photons: the relative difference has sd ~ sqrt(0.25 / k) =
  // 0.06. Asserted: mean relative difference < 0.08, max (of 400) < 0.35, and RMSE against
  // the analytic E at most 1.2x the direct estimate's.
  Pcg32 rng(6);
  std::vector<double> rel;
  double se_lookup = 0, se_direct = 0;
  for (int i = 0; i < 400; ++i) {
    Vec3 x((rng.next_float() * 2 - 1) * 1.2f, (rng.next_float() * 2 - 1) * 1.2f, 0);
    double direct = irradiance_estimate(global, q, x, {0, 0, 1}, o).x,
           look = rp.lookup(x, {0, 0, 1}).value_or(Color()).x;
    double truth = point_light_irradiance(x);
    rel.push_back(std::fabs(look - direct) / direct);
    se_lookup += sqr(static_cast<float>((look - truth) / truth));
    se_direct += sqr(static_cast<float>((direct - truth) / truth));
  }
  double mean_rel = mean_var(rel).mean, max_rel = *std::max_element(rel.begin(), rel.end());
  std::printf("lookup vs direct: mean rel diff %.4f, max %.4f; RMSE lookup %.4f direct %.4f\n",
              mean_rel, max_rel, std::sqrt(se_lookup / 400), std::sqrt(se_direct / 400));
  EXPECT_LT(mean_rel, 0.08);
  EXPECT_LT(max_rel, 0.35);
  EXPECT_LT(se_lookup, 1.44 * se_direct);
}

// In a corner the nearest radiance photon may lie on the wall; a floor lookup must return
// the nearest radiance photon with a compatible normal whose estimate's disc covers the
// point (checked against a brute-force scan).
TEST(RadiancePhotons, LookupPicksACompatibleCoveringPhoton) {
  Pcg32 rng(47);
  Vec3 wi = normalize(Vec3(1, 0.3f, 1));
  auto floor = uniform_rect(rng, 10000, {0, -1, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 1}, wi, 1e-3f);
  auto wall = uniform_rect(rng, 10000, {0, -1, 0}, {0, 0, 1}, {0, 2, 0}, {1, 0, 0}, wi, 1e-3f);
  floor.insert(floor.end(), wall.begin(), wall.end());
  PhotonMap global(floor);
  EstimateOptions o;
  o.k = 30;
  o.max_radius = 0.3f;
  RadiancePhotons rp = RadiancePhotons::build(global, 0.25f, o);
  int tested = 0;
  for (size_t i = 0; i < rp.size(); ++i) {
    const Photon& w = rp.map()[i];
    if (!(w.surface_normal().x > 0.99f && w.position.z < 0.02f))
      continue;  // wall photons near the floor
    ++tested;
    // on the wall photon itself, with the wall normal: that photon (its disc holds itself)
    auto self = rp.nearest(w.position, {1, 0, 0});
    ASSERT_TRUE(self.has_value());
    EXPECT_EQ(rp.map()[*self].position, w.position);
    // with the floor normal: a floor photon, the nearest covering one
    Vec3 x = w.position;
    auto got = rp.nearest(x, {0, 0, 1});
    ASSERT_TRUE(got.has_value());
    EXPECT_GT(rp.map()[*got].surface_normal().z, 0.99f);
    float best = kInf;
    for (size_t j = 0; j < rp.size(); ++j) {
      const Photon& p = rp.map()[j];
      const float d2 = distance2(x, p.position);
      if (dot(p.surface_normal(), Vec3(0, 0, 1)) >= o.normal_threshold && d2 <= rp.radius2(j))
        best = std::min(best, d2);
    }
    EXPECT_EQ(distance2(x, rp.map()[*got].position), best);
    EXPECT_EQ(rp.lookup(x, {0, 0, 1})->x, rp.irradiance(*got).x);
  }
  EXPECT_GT(tested, 10);
  // No compatible photon (normal pointing down): none.
  EXPECT_FALSE(rp.lookup({0.5f, 0, 0}, {0, 0, -1}).has_value());
  // Far outside every photon's disc (but within max_radius of some): none either.
  EXPECT_FALSE(rp.lookup({1.2f, 0, 0}, {0, 0, 1}).has_value());
}

// ---------------------------------------------------------------- hard cases

TEST(HardCases, EmptyMap) {
  PhotonMap empty, empty2(std::vector<Photon>{});
  PhotonQuery q;
  for (const PhotonMap* m : {&empty, &empty2}) {
    EXPECT_TRUE(m->empty());
    EXPECT_TRUE(q.knn(*m, {0, 0, 0}, 10).empty());
    EXPECT_TRUE(q.radius(*m, {0, 0, 0}, 1).empty());
    EXPECT_EQ(irradiance_estimate(*m, q, {0, 0, 0}, {0, 0, 1}, {}).x, 0.0f);
    EXPECT_EQ(radiance_estimate(*m, q, {0, 0, 0}, {0, 0, 1}, {0, 0, 1}, Bsdf{}, Frame(), {}).x,
              0.0f);
    RadiancePhotons rp = RadiancePhotons::build(*m);
    EXPECT_TRUE(rp.empty());
    EXPECT_FALSE(rp.lookup({0, 0, 0}, {0, 0, 1}).has_value());
  }
  EXPECT_EQ(empty.index_bytes(), 0u);
}

TEST(HardCases, KLargerThanTheMapUsesMaxRadius) {
  Pcg32 rng(51);
  auto v = uniform_rect(rng, 10, {-0.1f, -0.1f, 0}, {0.2f, 0, 0}, {0, 0.2f, 0}, {0, 0, 1},
                        {0, 0, 1}, 0.5f);
  PhotonMap map(v);
  PhotonQuery q;
  EXPECT_EQ(q.knn(map, {0, 0, 0}, 50).size(), 10u);
  EstimateOptions o;
  o.k = 50;
  o.max_radius = 1;
  auto g = gather_photons(map, q, {0, 0, 0}, {0, 0, 1}, o);
  EXPECT_EQ(g.photons.size(), 10u);
  EXPECT_EQ(g.radius2, 1.0f);
  EXPECT_NEAR(irradiance_estimate(map, q, {0, 0, 0}, {0, 0, 1}, o).x, 10 * 0.5 / kPi, 1e-6);
}

// Every photon at one point: r = 0 is floored to kMinRadiusFraction * max_radius.
TEST(HardCases, AllPhotonsAtOnePointGiveFiniteValues) {
  std::vector<Photon> v(100, make_photon({0.3f, 0.3f, 0.3f}, Color(0.01f), {0, 0, 1}, {0, 0, 1}));
  PhotonMap map(v);
  PhotonQuery q;
  EstimateOptions o;
  o.k = 10;
  o.max_radius = 0.5f;
  for (Filter f : {Filter::Box, Filter::Cone, Filter::Gaussian}) {
    o.filter = f;
    auto g = gather_photons(map, q, {0.3f, 0.3f, 0.3f}, {0, 0, 1}, o);
    EXPECT_EQ(g.photons.size(), 10u);
    float rmin = 0.5f * kMinRadiusFraction;
    EXPECT_FLOAT_EQ(g.radius2, rmin * rmin);
    Color e = irradiance_estimate(map, q, {0.3f, 0.3f, 0.3f}, {0, 0, 1}, o);
    EXPECT_TRUE(is_finite(e));
    EXPECT_NEAR(e.x, 10 * 0.01 * filter_weight(o, 0, rmin * rmin) / (kPi * rmin * rmin),
                1e-3 * e.x);
  }
  // Off the point, in the plane: all photons at distance 0.2, the radius is 0.2.
  o.filter = Filter::Box;
  auto g = gather_photons(map, q, {0.5f, 0.3f, 0.3f}, {0, 0, 1}, o);
  EXPECT_EQ(g.photons.size(), 10u);
  EXPECT_NEAR(g.radius2, 0.04f, 1e-6f);
  o.k = 500;  // more than the map: r = max_radius
  EXPECT_NEAR(irradiance_estimate(map, q, {0.3f, 0.3f, 0.3f}, {0, 0, 1}, o).x,
              100 * 0.01 / (kPi * 0.25), 1e-4);
}

TEST(HardCases, QueryOnAPhotonAndNonFiniteQueries) {
  PhotonMap map(point_light_plane(20000, 9));
  PhotonQuery q;
  EstimateOptions o;
  o.max_radius = 1;
  Vec3 on = map[123].position;
  auto nn = q.knn(map, on, 1);
  ASSERT_EQ(nn.size(), 1u);
  EXPECT_EQ(nn[0].dist2, 0.0f);
  Color e = irradiance_estimate(map, q, on, {0, 0, 1}, o);
  EXPECT_TRUE(is_finite(e));
  EXPECT_GT(e.x, 0);
  float nan = std::nanf(""), inf = kInf;
  for (Vec3 bad : {Vec3(nan, 0, 0), Vec3(0, inf, 0), Vec3(nan, nan, nan)}) {
    EXPECT_TRUE(q.knn(map, bad, 10).empty());
    EXPECT_TRUE(q.radius(map, bad, 1).empty());
    EXPECT_EQ(irradiance_estimate(map, q, bad, {0, 0, 1}, o).x, 0.0f);
    EXPECT_EQ(irradiance_estimate(map, q, {0, 0, 0}, bad, o).x, 0.0f);  // as a normal
    EXPECT_EQ(radiance_estimate(map, q, bad, {0, 0, 1}, {0, 0, 1}, Bsdf{}, Frame(), o).x, 0.0f);
  }
  EXPECT_EQ(irradiance_estimate(map, q, {0, 0, 0}, {0, 0, 0}, o).x, 0.0f);  // zero normal
  EXPECT_TRUE(q.knn(map, {0, 0, 0}, 0).empty());
  EXPECT_TRUE(q.radius(map, {0, 0, 0}, -1).empty());
  EXPECT_TRUE(q.radius(map, {0, 0, 0}, nan).empty());
  // Photons with a non-finite position are dropped when the map is built.
  std::vector<Photon> v = {make_photon({0, 0, 0}, Color(1.0f), {0, 0, 1}, {0, 0, 1}),
                           make_photon({nan, 0, 0}, Color(1.0f), {0, 0, 1}, {0, 0, 1})};
  EXPECT_EQ(PhotonMap(v).size(), 1u);
}

TEST(HardCases, InvalidOptionsThrow) {
  PhotonMap map(point_light_plane(1000, 9));
  PhotonQuery q;
  auto bad = [&](auto mutate) {
    EstimateOptions o;
    mutate(o);
    EXPECT_THROW(irradiance_estimate(map, q, {0, 0, 0}, {0, 0, 1}, o), std::invalid_argument);
  };
  bad([](EstimateOptions& o) { o.k = 0; });
  bad([](EstimateOptions& o) { o.max_radius = 0; });
  bad([](EstimateOptions& o) { o.max_radius = -1; });
  bad([](EstimateOptions& o) { o.max_radius = kInf; });
  bad([](EstimateOptions& o) { o.max_radius = std::nanf(""); });
  bad([](EstimateOptions& o) { o.cone_k = 0.5f; });
  bad([](EstimateOptions& o) { o.flatten = 0.5f; });
  bad([](EstimateOptions& o) { o.normal_threshold = 2; });
  EXPECT_THROW(RadiancePhotons::build(map, 0.0f), std::invalid_argument);
  EXPECT_THROW(RadiancePhotons::build(map, 1.5f), std::invalid_argument);
}

// ---------------------------------------------------------------- threads and allocation

TEST(PhotonMapQuery, SteadyStateQueriesAllocateNothing) {
  PhotonMap map(point_light_plane(50000, 13));
  EstimateOptions o;
  o.max_radius = 1;
  RadiancePhotons rp = RadiancePhotons::build(map, 0.25f, o);
  PhotonQuery q;
  Bsdf bsdf;
  Frame frame;
  auto run = [&](int n) {
    Pcg32 rng(3);
    for (int i = 0; i < n; ++i) {
      Vec3 x(rng.next_float() * 2 - 1, rng.next_float() * 2 - 1, 0);
      q.knn(map, x, 50, 0.5f);
      q.radius(map, x, 0.05f);
      irradiance_estimate(map, q, x, {0, 0, 1}, o);
      radiance_estimate(map, q, x, {0, 0, 1}, {0, 0, 1}, bsdf, frame, o);
      rp.lookup(x, {0, 0, 1});
    }
  };
  run(300);  // warm up the buffers
  g_allocations = 0;
  g_count_allocations = true;
  run(300);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
}

TEST(PhotonMapQuery, ConcurrentQueriesMatchSerialOnes) {
  PhotonMap map(clustered(50000, 17));
  std::vector<Vec3> qs;
  Pcg32 rng(19);
  for (int i = 0; i < 4000; ++i)
    qs.push_back({rng.next_float(), rng.next_float(), rng.next_float()});
  std::vector<std::vector<Neighbor>> serial(qs.size()), parallel(qs.size());
  PhotonQuery q;
  for (size_t i = 0; i < qs.size(); ++i) {
    auto r = q.knn(map, qs[i], 20, 0.2f);
    serial[i].assign(r.begin(), r.end());
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, qs.size(), 16),
                    [&](const tbb::blocked_range<size_t>& r) {
                      PhotonQuery local;
                      for (size_t i = r.begin(); i != r.end(); ++i) {
                        auto res = local.knn(map, qs[i], 20, 0.2f);
                        parallel[i].assign(res.begin(), res.end());
                      }
                    });
  for (size_t i = 0; i < qs.size(); ++i) {
    ASSERT_EQ(serial[i].size(), parallel[i].size());
    for (size_t j = 0; j < serial[i].size(); ++j) {
      ASSERT_EQ(serial[i][j].index, parallel[i][j].index);
      ASSERT_EQ(serial[i][j].dist2, parallel[i][j].dist2);
    }
  }
}

}  // namespace
}  // namespace caustic
