// The Embree scene: robust ray origins at any scale (no self-intersection, no leaks out of a
// closed mesh), hit points and normals, occlusion, and the camera's projection round trip.
#include <gtest/gtest.h>

#include <map>

#include "core/camera.h"
#include "core/rng.h"
#include "core/scene.h"
#include "core/warp.h"
#include "scene_builder.h"

namespace caustic {
namespace {

/// A closed icosphere (outward CCW normals) of radius r around c.
SceneData icosphere(Vec3 c, float r, int subdivisions) {
  const float t = (1 + std::sqrt(5.0f)) / 2;
  std::vector<Vec3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<uint32_t, 3>> f = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Vec3& p : v) p = normalize(p);
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(normalize(v[a] + v[b]));
      return mid[key] = static_cast<uint32_t>(v.size() - 1);
    };
    std::vector<std::array<uint32_t, 3>> g;
    for (auto [a, b, cc] : f) {
      uint32_t ab = midpoint(a, b), bc = midpoint(b, cc), ca = midpoint(cc, a);
      g.insert(g.end(), {{a, ab, ca}, {b, bc, ab}, {cc, ca, bc}, {ab, bc, ca}});
    }
    f = g;
  }
  SceneData s;
  s.source = "icosphere";
  s.materials.push_back(test::lambert(Color(0.5f)));
  for (Vec3 p : v) {
    s.positions.push_back(c + p * r);
    s.normals.push_back({});
    s.uvs.push_back({});
  }
  for (auto tri : f) s.triangles.push_back({tri, 0, false, false});
  s.cameras.push_back(test::camera_at(c, c + Vec3(0, 0, -1)));
  return s;
}

class RobustOrigins : public ::testing::TestWithParam<float> {};

TEST_P(RobustOrigins, NoSelfHitsNoLeaks) {
  const float scale = GetParam();
  const Vec3 center = Vec3(3.1f, -2.7f, 1.3f) * (10 * scale);  // far from the origin: big floats
  Scene scene(icosphere(center, scale, 3));
  Pcg32 rng(42);
  int leaks = 0, self_hits = 0, escapes_missing = 0, blocked = 0;
  constexpr int kRays = 20000;
  for (int i = 0; i < kRays; ++i) {
    Ray r{center, warp::uniform_sphere(rng.next_2d()), kInf};
    auto hit = scene.intersect(r);
    ASSERT_TRUE(hit.has_value()) << "ray from the centre escaped a closed sphere";
    // Inward bounce: must hit the sphere again, well away from the start.
    Vec3 n_in = -hit->ng;
    Frame f(n_in);
    Vec3 local = warp::cosine_hemisphere(rng.next_2d());
    local.z = std::max(local.z, 0.05f);
    Vec3 w = normalize(f.to_world(local));
    auto again = scene.intersect(Scene::spawn(*hit, w));
    if (!again)
      ++leaks;
    else if (again->t < 1e-3f * scale || again->prim == hit->prim)
      ++self_hits;
    // Outward: nothing outside, so the ray must escape without touching the surface it left.
    Vec3 out = normalize(Frame(hit->ng).to_world(warp::cosine_hemisphere(rng.next_2d())));
    if (scene.intersect(Scene::spawn(*hit, out))) ++escapes_missing;
    // Shadow ray between two surface points inside: unoccluded.
    if (again && scene.occluded(Scene::spawn_to(*hit, *again))) ++blocked;
  }
  EXPECT_EQ(leaks, 0);
  EXPECT_EQ(self_hits, 0);
  EXPECT_EQ(escapes_missing, 0);
  EXPECT_EQ(blocked, 0);
}

INSTANTIATE_TEST_SUITE_P(Scales, RobustOrigins, ::testing::Values(1e-4f, 1e-2f, 1.0f, 1e2f, 1e4f));

/// Rays from inside a closed icosphere aimed exactly at points on its shared edges, with each
/// traversal mode: how many escape between the two triangles of an edge.
int edge_misses(Traversal traversal, int rays) {
  const float r = 1.0f;
  Scene scene(icosphere(Vec3(0.3f, -0.2f, 0.1f), r, 3), traversal);
  const auto& tris = scene.triangles();
  Pcg32 rng(7);
  int misses = 0;
  for (int i = 0; i < rays; ++i) {
    const TriangleData& t = tris[rng.next_u32() % tris.size()];
    const Vec3 corner[3] = {t.p0, t.p0 + t.e1, t.p0 + t.e2};
    const uint32_t e = rng.next_u32() % 3;
    const Vec3 a = corner[e], b = corner[(e + 1) % 3];
    const Vec3 target = a + (b - a) * rng.next_float();
    const Vec3 o = Vec3(0.3f, -0.2f, 0.1f) +
                   warp::uniform_sphere(rng.next_2d()) * (0.9f * r * rng.next_float());
    misses += !scene.intersect(Ray{o, normalize(target - o), kInf}).has_value();
  }
  return misses;
}

// Robust traversal is watertight: no ray aimed at a shared edge slips through. Fast traversal
// (Embree's default) is not, which is what the flag trades for speed; it lost 3-7 % of such
// rays when measured (Embree 3.13, AVX-512). The second assertion keeps the first meaningful:
// if fast mode ever stopped leaking here, this test could no longer tell the modes apart.
TEST(Scene, RobustTraversalIsWatertightAtSharedEdges) {
  constexpr int kRays = 20000;
  EXPECT_EQ(edge_misses(Traversal::Robust, kRays), 0);
  const int fast = edge_misses(Traversal::Fast, kRays);
  EXPECT_GT(fast, kRays / 1000) << fast << " of " << kRays << " rays missed with fast traversal";
}

TEST(Scene, TraversalNamesRoundTrip) {
  for (Traversal t : {Traversal::Robust, Traversal::Fast})
    EXPECT_EQ(parse_traversal(traversal_name(t)), t);
  EXPECT_THROW(parse_traversal("watertight"), std::invalid_argument);
}

TEST(Scene, HitPointNormalAndOcclusion) {
  SceneData s;
  s.source = "quad";
  s.materials.push_back(test::lambert(Color(0.5f)));
  test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);  // y = 0, normal +y
  s.cameras.push_back(test::camera_at({0, 1, 3}, {0, 0, 0}));
  Scene scene(s);
  auto hit = scene.intersect({{0.25f, 2, 0.5f}, {0, -1, 0}, kInf});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 2, 1e-5);
  EXPECT_NEAR(hit->p.x, 0.25f, 1e-6);
  EXPECT_NEAR(hit->p.z, 0.5f, 1e-6);
  EXPECT_NEAR(hit->ng.y, 1, 1e-6);
  EXPECT_TRUE(scene.occluded({{0.25f, 2, 0.5f}, {0, -1, 0}, 3}));
  EXPECT_FALSE(scene.occluded({{0.25f, 2, 0.5f}, {0, -1, 0}, 1.9f}));
  EXPECT_FALSE(scene.intersect({{2, 2, 0}, {0, -1, 0}, kInf}).has_value());
}

TEST(Camera, ProjectionInvertsGeneration) {
  Camera c = test::camera_at({0.3f, 1, 4}, {0, 0.5f, 0}, 0.7f);
  PerspectiveCamera cam(c, 64, 48);
  Pcg32 rng(3);
  for (int i = 0; i < 1000; ++i) {
    Vec2 raster{rng.next_float() * 64, rng.next_float() * 48};
    Ray r = cam.generate(raster);
    auto conn = cam.connect(r.o + r.d * (1 + 5 * rng.next_float()));
    ASSERT_TRUE(conn);
    EXPECT_NEAR(conn->raster.x, raster.x, 2e-3);
    EXPECT_NEAR(conn->raster.y, raster.y, 2e-3);
  }
  // Top-left pixel looks up and to the left (+Y up, +X right, pixel (0,0) top left).
  Ray tl = cam.generate({0, 0});
  EXPECT_GT(dot(tl.d, c.up), 0);
  EXPECT_LT(dot(tl.d, c.right), 0);
  EXPECT_FALSE(cam.connect(c.position - c.forward).has_value());  // behind the camera
}

TEST(Camera, ImportanceIntegratesToOneOverTheImage) {
  // Sum over pixels of the importance * r^2 * dA on a plane facing the camera: the camera's
  // importance over the whole image integrates (with the pixel normalisation) to the pixel
  // count, i.e. each pixel's weights integrate to 1 over the plane region it sees.
  Camera c = test::camera_at({0, 0, 0}, {0, 0, -1}, 0.9f);
  PerspectiveCamera cam(c, 8, 6);
  const float z = -2, half = 4;
  Pcg32 rng(9);
  double sum = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i) {
    Vec3 p{(rng.next_float() * 2 - 1) * half, (rng.next_float() * 2 - 1) * half, z};
    auto conn = cam.connect(p);
    if (!conn) continue;
    float cos_surface = std::fabs(conn->wi.z);
    sum += conn->importance * cos_surface * (2 * half) * (2 * half);
  }
  EXPECT_NEAR(sum / n, 8.0 * 6.0, 0.02 * 48);
}

}  // namespace
}  // namespace caustic
