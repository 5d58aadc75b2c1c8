// Lightmaps (docs/lightmaps.md): texel areas, baking against an analytic irradiance, leaks,
// chart borders, determinism, TEXCOORD_1, the lightmap method and gather source against
// `path`, and the command line (maps, bake).
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <tuple>

#include "cli_util.h"
#include "core/image_io.h"
#include "lightmaps/lightmap.h"
#include "passes/pass.h"
#include "photon/shoot.h"
#include "render_util.h"
#include "scene_builder.h"
#include "scenes/loader.h"
#include "stats.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::add_quad;
using test::lambert;

/// add_quad, with the new triangles given to mesh `mesh`.
void quad(SceneData& s, Vec3 p, Vec3 a, Vec3 b, uint32_t material, uint32_t mesh) {
  add_quad(s, p, a, b, material);
  s.triangles[s.triangles.size() - 1].mesh = mesh;
  s.triangles[s.triangles.size() - 2].mesh = mesh;
}

void sphere(SceneData& s, Vec3 c, float r, int rings, int segments, uint32_t material,
            uint32_t mesh) {
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      float th = kPi * i / rings, ph = 2 * kPi * j / segments;
      Vec3 d(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      s.positions.push_back(c + d * r);
      s.normals.push_back(d);
      s.uvs.push_back({});
    }
  auto v = [&](int i, int j) {
    return base + static_cast<uint32_t>(i * segments + (j % segments));
  };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      if (i > 0)
        s.triangles.push_back(
            {{v(i, j), v(i, j + 1), v(i + 1, j)}, material, true, false, false, mesh});
      if (i < rings - 1)
        s.triangles.push_back(
            {{v(i, j + 1), v(i + 1, j + 1), v(i + 1, j)}, material, true, false, false, mesh});
    }
}

double triangle_area(const SceneData& s, const Triangle& t) {
  return 0.5 * length(cross(s.positions[t.v[1]] - s.positions[t.v[0]],
                            s.positions[t.v[2]] - s.positions[t.v[0]]));
}

ShootResult shoot(const Scene& scene, uint64_t photons, SamplerKind sampler = SamplerKind::Sobol,
                  uint64_t seed = 7) {
  ShootOptions o;
  o.global_photons = photons;
  o.record_hits = true;
  o.sampler = sampler;
  o.seed = seed;
  o.quiet = true;
  return shoot_photons(scene, o);
}

/// A scene of three meshes: a plane whose size is no multiple of a texel, a sphere (many small
/// charts) and a tilted quad plus a sliver triangle (a chart thinner than a texel).
SceneData mixed_scene() {
  SceneData s;
  s.materials.push_back(lambert(Color(0.6f)));
  s.meshes = {{"plane", -1, -1}, {"sphere", -1, -1}, {"tilted", -1, -1}};
  quad(s, {0, 0, 0}, {0, 0, 0.77f}, {1.03f, 0, 0}, 0, 0);
  sphere(s, {0.5f, 0.4f, 0.4f}, 0.2f, 8, 12, 0, 1);
  quad(s, {0.1f, 0.2f, 0.9f}, {0.5f, 0.3f, 0.1f}, {-0.1f, 0.2f, 0.4f}, 0, 2);
  const uint32_t b = static_cast<uint32_t>(s.positions.size());
  for (Vec3 p : {Vec3(0.2f, 0.9f, 0.1f), Vec3(0.9f, 0.9f, 0.1f), Vec3(0.2f, 0.9005f, 0.1003f)}) {
    s.positions.push_back(p);
    s.normals.push_back({});
    s.uvs.push_back({});
  }
  s.triangles.push_back({{b, b + 1, b + 2}, 0, false, false, false, 2});
  return s;
}

// Every piece of every triangle is counted once: the texel areas of a mesh add up to its
// surface area (exactly up to rounding), before any photon is traced, at any density; the
// regions valid texels stand for add up to it too.
TEST(LightmapAtlas, TexelAreasSumToTheMeshArea) {
  SceneData s = mixed_scene();
  for (float tpm : {3.7f, 17.0f, 64.0f, 0.0f}) {
    LightmapOptions o;
    o.atlas.texels_per_meter = tpm;
    o.atlas.texel_budget = 20000;
    Lightmaps maps(s, o);
    ASSERT_EQ(maps.grids().size(), 3u);
    if (tpm == 0) {
      EXPECT_LE(maps.texels(), 20000u);
    }
    for (size_t m = 0; m < 3; ++m) {
      double mesh_area = 0;
      for (const Triangle& t : s.triangles)
        if (t.mesh == m) mesh_area += triangle_area(s, t);
      const LightmapGrid& g = maps.grids()[m];
      double texels = 0, regions = 0;
      for (size_t t = 0; t < g.area.size(); ++t) {
        EXPECT_TRUE(std::isfinite(g.area[t])) << "texel " << t << ": " << g.area[t];
        EXPECT_GE(g.area[t], 0) << "texel " << t;
        texels += g.area[t];
        if (g.state[t] == texel_state::kValid) regions += g.region_area[t];
      }
      EXPECT_NEAR(texels / mesh_area, 1.0, 1e-5) << "mesh " << m << " at " << tpm << " texels/m";
      EXPECT_NEAR(regions / mesh_area, 1.0, 1e-5) << "mesh " << m << " at " << tpm << " texels/m";
      EXPECT_NEAR(maps.atlas().meshes[m].area / mesh_area, 1.0, 1e-6);
    }
    for (size_t i = 0; i < s.triangles.size(); ++i) {
      const MeshAtlas& ma = maps.atlas().meshes[maps.atlas().tri_mesh[i]];
      for (Vec2 p : maps.atlas().tri_texel[i]) {
        // Inside the chart's one-texel padding.
        EXPECT_GE(p.x, 1) << "triangle " << i;
        EXPECT_LE(p.x, ma.width - 1) << "triangle " << i;
        EXPECT_GE(p.y, 1) << "triangle " << i;
        EXPECT_LE(p.y, ma.height - 1) << "triangle " << i;
      }
    }
  }
}

// A plane lit by a directional light perpendicular to it: every photon is direct, of equal
// power, and lands uniformly, so each texel's count is binomial with p = its area / the plane's.
// (1) The texels' irradiance has mean E0 = the light's irradiance (one-sample t-test over texels,
// alpha = 0.01; power: its standard error is under 0.5% of E0, so an area off by 2% fails);
// (2) the counts fit the multinomial of texel areas (Pearson chi-square, alpha = 0.01), which
// catches areas wrong for some texels only (the partial texels at the plane's edges).
TEST(Lightmaps, UniformlyLitPlaneGivesTheAnalyticIrradiance) {
  SceneData s;
  s.materials.push_back(lambert(Color(0.0f)));
  s.meshes = {{"plane", -1, -1}};
  quad(s, {0, 0, 0}, {0, 0, 0.77f}, {1.03f, 0, 0}, 0, 0);
  PunctualLight sun;
  sun.kind = PunctualKind::Directional;
  sun.direction = {0, -1, 0};
  const Color e0(2.0f, 1.0f, 0.5f);
  sun.intensity = e0;
  s.lights.push_back(sun);
  const double plane_area = 1.03 * 0.77;
  Scene scene(s);
  ShootResult shot = shoot(scene, 200000, SamplerKind::Independent);
  ASSERT_FALSE(shot.global.photons.empty());
  const double p = shot.global.photons[0].power.x;  // every photon carries the same power
  LightmapOptions o;
  o.atlas.texels_per_meter = 20;
  Lightmaps maps(scene.data(), o);
  BakeStats b = maps.bake(shot.global.photons, shot.global.hits);
  EXPECT_EQ(b.dropped, 0u);
  EXPECT_EQ(b.photons, shot.global.photons.size());
  const LightmapGrid& g = maps.grids()[0];
  std::vector<double> e, observed, expected;
  const double n_plane = static_cast<double>(shot.global.photons.size());
  for (size_t t = 0; t < g.area.size(); ++t) {
    if (g.state[t] != texel_state::kValid) continue;
    const Color v = g.value[0][t];  // front, full
    EXPECT_NEAR(v.y / v.x, 0.5, 1e-5);
    e.push_back(v.x);
    observed.push_back(std::round(v.x * g.region_area[t] / p));
    expected.push_back(n_plane * g.region_area[t] / plane_area);
    EXPECT_EQ(g.value[2][t].x, 0.0f) << "light on the back side";
    EXPECT_EQ(g.value[1][t].x, 0.0f) << "direct photons in the indirect layer";
  }
  ASSERT_GT(e.size(), 300u);
  test::MeanVar mv = test::mean_var(e);
  EXPECT_LT(mv.standard_error(), 0.005 * e0.x);
  EXPECT_GT(test::t_test_one_sample(e, e0.x), 0.01) << "mean " << mv.mean << " vs " << e0.x;
  test::ChiSquareResult chi = test::chi_square(observed, expected);
  EXPECT_GT(chi.p_value, 0.01) << chi.message << " statistic " << chi.statistic << " dof "
                               << chi.dof;
  // Interpolated lookups stay within the texels' range everywhere on the plane.
  const auto [lo, hi] = std::minmax_element(e.begin(), e.end());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  for (int i = 0; i < 2000; ++i) {
    float b1 = u(rng), b2 = u(rng);
    if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
    float v =
        maps.irradiance(static_cast<uint32_t>(i % 2), b1, b2, {0, 1, 0}, LightmapLayer::Full).x;
    EXPECT_GE(v, *lo * (1 - 1e-5));
    EXPECT_LE(v, *hi * (1 + 1e-5));
  }
}

/// Two rooms side by side, x in [0, 1] (lit by a ceiling light) and [1, 2] (closed, dark),
/// separated by a single-sided wall at x = 1; floor, ceiling and the z walls run through both.
SceneData two_rooms() {
  SceneData s;
  s.materials.push_back(lambert(Color(0.5f)));
  s.materials.push_back(lambert(Color(0.0f), Color(20.0f)));
  quad(s, {0, 0, 0}, {0, 0, 1}, {2, 0, 0}, 0, 0);                    // floor
  quad(s, {0, 1, 0}, {2, 0, 0}, {0, 0, 1}, 0, 0);                    // ceiling
  quad(s, {0, 0, 0}, {2, 0, 0}, {0, 1, 0}, 0, 0);                    // z = 0
  quad(s, {0, 0, 1}, {0, 1, 0}, {2, 0, 0}, 0, 0);                    // z = 1
  quad(s, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0, 0);                    // x = 0
  quad(s, {2, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0, 0);                    // x = 2
  quad(s, {1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0, 0);                    // the wall between, x = 1
  quad(s, {0.35f, 0.98f, 0.35f}, {0.3f, 0, 0}, {0, 0, 0.3f}, 1, 0);  // light, facing down
  return s;
}

/// The lightmap seen along a ray (the side the ray comes from).
Color seen(const Scene& scene, const Lightmaps& maps, Vec3 o, Vec3 d, LightmapLayer layer) {
  auto hit = scene.intersect(Ray{o, normalize(d)});
  if (!hit) return Color(-1.0f);
  return maps.irradiance(hit->prim, hit->bary.x, hit->bary.y, -d, layer);
}

// Light cannot leak through the wall between the rooms: its dark side reads exactly zero (the
// lightmap is stored per side). The floor, ceiling and side walls run under the wall in one
// chart, so the texels straddling it mix both rooms: in the dark room's inside corner the
// lightmap reads light within two texels of the wall only (exactly zero beyond), and the dark
// floor's mean stays under 1.5% of the lit floor's (measured 0.6% at 30.5 texels/m). A fixed
// bound: the leak is the bias of texels that straddle the wall, not noise.
TEST(Lightmaps, NoLeakThroughWallsAndBoundedAtTheInsideCorner) {
  Scene scene(two_rooms());
  ShootResult shot = shoot(scene, 200000);
  LightmapOptions o;
  o.atlas.texels_per_meter = 30.5f;
  Lightmaps maps(scene.data(), o);
  maps.bake(shot.global.photons, shot.global.hits);
  const float texel = 1 / 30.5f;
  double lit_wall = 0, dark_wall = 0, lit_floor = 0, dark_floor = 0, far_max = 0;
  int n = 0;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      const float a = (i + 0.5f) / 40, c = (j + 0.5f) / 40;
      for (LightmapLayer l : {LightmapLayer::Full, LightmapLayer::Indirect}) {
        dark_wall = std::max<double>(dark_wall,
                                     max_component(seen(scene, maps, {1.5f, a, c}, {-1, 0, 0}, l)));
        if (l == LightmapLayer::Full)
          lit_wall += luminance(seen(scene, maps, {0.5f, a, c}, {1, 0, 0}, l));
      }
      lit_floor += luminance(seen(scene, maps, {a, 0.5f, c}, {0, -1, 0}, LightmapLayer::Full));
      const float x = 1 + a;
      const Color f = seen(scene, maps, {x, 0.5f, c}, {0, -1, 0}, LightmapLayer::Full);
      ASSERT_GE(min_component(f), 0.0f);
      dark_floor += luminance(f);
      if (x > 1 + 2 * texel) far_max = std::max<double>(far_max, max_component(f));
      // The inside corner of the dark room: floor against the z = 0 wall, and the wall itself.
      const Color w = seen(scene, maps, {x, 0.5f * a, 0.5f}, {0, 0, -1}, LightmapLayer::Full);
      if (x > 1 + 2 * texel) far_max = std::max<double>(far_max, max_component(w));
      ++n;
    }
  EXPECT_GT(lit_wall / n, 1.0);
  EXPECT_EQ(dark_wall, 0.0) << "light through the wall";
  EXPECT_EQ(far_max, 0.0) << "light beyond the straddling texels";
  const double leak = dark_floor / lit_floor;
  EXPECT_LT(leak, 0.015) << "dark floor / lit floor";
  std::printf("leak at the inside corner: dark / lit floor = %.4f\n", leak);
}

// Bilinear lookups anywhere on every triangle (corners, edges, outside by rounding) are finite
// and within the range of the filled texels of that triangle's own chart, on both sides and in
// both layers. A TEXCOORD_1 mesh with two charts touching in the atlas (one lit, one dark)
// checks that lookups never read a neighbouring chart.
TEST(Lightmaps, BilinearLookupsAtChartBordersStayFiniteAndInRange) {
  SceneData s = mixed_scene();
  // A closed box around everything, lit by a point light inside.
  s.meshes.push_back({"box", -1, -1});
  const uint32_t box = 3;
  quad(s, {-1, -1, -1}, {0, 0, 3}, {3, 0, 0}, 0, box);
  quad(s, {-1, 2, -1}, {3, 0, 0}, {0, 0, 3}, 0, box);
  quad(s, {-1, -1, -1}, {3, 0, 0}, {0, 3, 0}, 0, box);
  quad(s, {-1, -1, 2}, {0, 3, 0}, {3, 0, 0}, 0, box);
  quad(s, {-1, -1, -1}, {0, 3, 0}, {0, 0, 3}, 0, box);
  quad(s, {2, -1, -1}, {0, 0, 3}, {0, 3, 0}, 0, box);
  // The TEXCOORD_1 mesh: a lit quad inside and a dark one outside the box, side by side in uv.
  s.meshes.push_back({"uv1", -1, -1});
  s.uv1s.assign(s.positions.size(), Vec2());
  quad(s, {0, -0.5f, 0}, {0, 0, 1}, {1, 0, 0}, 0, 4);
  quad(s, {0, -3, 0}, {0, 0, 1}, {1, 0, 0}, 0, 4);
  for (Vec2 uv : {Vec2{0, 0}, Vec2{0, 1}, Vec2{0.5f, 1}, Vec2{0.5f, 0}, Vec2{0.5f, 0},
                  Vec2{0.5f, 1}, Vec2{1, 1}, Vec2{1, 0}})
    s.uv1s.push_back(uv);
  for (size_t i = s.triangles.size() - 4; i < s.triangles.size(); ++i)
    s.triangles[i].has_uv1 = true;
  PunctualLight l;
  l.position = {0.5f, 1.5f, 0.5f};
  l.intensity = Color(3.0f);
  s.lights.push_back(l);
  Scene scene(s);
  ShootResult shot = shoot(scene, 100000);
  LightmapOptions o;
  o.atlas.texels_per_meter = 12;
  Lightmaps maps(scene.data(), o);
  ASSERT_TRUE(maps.atlas().meshes[4].from_uv1);
  maps.bake(shot.global.photons, shot.global.hits);
  const LightmapAtlas& a = maps.atlas();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<Vec2> bary = {{0, 0},
                            {1, 0},
                            {0, 1},
                            {0.5f, 0},
                            {0, 0.5f},
                            {0.5f, 0.5f},
                            {1.0f / 3, 1.0f / 3},
                            {-1e-6f, 0.5f},
                            {1 + 1e-6f, 0},
                            {0.5f, 0.5f + 1e-6f}};
  for (int i = 0; i < 8; ++i) {
    float b1 = u(rng), b2 = u(rng);
    if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
    bary.push_back({b1, b2});
  }
  int checked = 0;
  for (uint32_t prim = 0; prim < s.triangles.size(); ++prim) {
    const LightmapGrid& g = maps.grids()[a.tri_mesh[prim]];
    const Vec3 ng =
        normalize(cross(s.positions[s.triangles[prim].v[1]] - s.positions[s.triangles[prim].v[0]],
                        s.positions[s.triangles[prim].v[2]] - s.positions[s.triangles[prim].v[0]]));
    for (int side = 0; side < 2; ++side)
      for (int layer = 0; layer < 2; ++layer) {
        float lo = kInf, hi = -kInf;
        for (size_t t = 0; t < g.area.size(); ++t)
          if (g.owner[t] == int32_t(a.tri_chart[prim]) && g.state[t] != texel_state::kEmpty)
            for (int c = 0; c < 3; ++c) {
              lo = std::min(lo, g.value[side * 2 + layer][t][c]);
              hi = std::max(hi, g.value[side * 2 + layer][t][c]);
            }
        ASSERT_LE(lo, hi) << "triangle " << prim << "'s chart has no filled texel";
        for (Vec2 b : bary) {
          Color v = maps.irradiance(prim, b.x, b.y, side ? -ng : ng, LightmapLayer(layer));
          ASSERT_TRUE(is_finite(v)) << "triangle " << prim;
          for (int c = 0; c < 3; ++c) {
            EXPECT_GE(v[c], lo - 1e-5f * hi) << "triangle " << prim << " at " << b.x << ", " << b.y;
            EXPECT_LE(v[c], hi * (1 + 1e-5f))
                << "triangle " << prim << " at " << b.x << ", " << b.y;
          }
          ++checked;
        }
      }
  }
  EXPECT_GT(checked, 5000);
  // The dark TEXCOORD_1 quad reads exactly zero, right up to the lit chart beside it.
  const uint32_t dark = static_cast<uint32_t>(s.triangles.size() - 2);
  for (Vec2 b : bary)
    EXPECT_EQ(max_component(maps.irradiance(dark, b.x, b.y, {0, 1, 0}, LightmapLayer::Full)), 0.0f);
  EXPECT_GT(max_component(maps.irradiance(dark - 2, 0.3f, 0.3f, {0, 1, 0}, LightmapLayer::Full)),
            0.0f);
}

// TEXCOORD_1 is the atlas when it is usable (texel coordinates = uv1 x resolution); outside
// [0, 1] the mesh gets automatic charts and a note naming it.
TEST(LightmapAtlas, UsesTexcoord1WhenValidElseChartsWithANote) {
  SceneData s;
  s.materials.push_back(lambert(Color(0.5f)));
  s.meshes = {{"good", -1, -1}, {"bad", -1, -1}};
  s.uv1s.assign(0, Vec2());
  quad(s, {0, 0, 0}, {0, 0, 1}, {1, 0, 0}, 0, 0);
  quad(s, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, 0, 1);
  s.uv1s = {{0, 0}, {0, 1}, {1, 1}, {1, 0}, {0, 0}, {0, 2}, {1, 2}, {1, 0}};
  for (Triangle& t : s.triangles) t.has_uv1 = true;
  LightmapOptions o;
  o.atlas.texels_per_meter = 16;
  Lightmaps maps(s, o);
  const MeshAtlas& good = maps.atlas().meshes[0];
  const MeshAtlas& bad = maps.atlas().meshes[1];
  EXPECT_TRUE(good.from_uv1);
  EXPECT_EQ(good.width, 16);
  EXPECT_FLOAT_EQ(maps.atlas().tri_texel[0][2].x, 16.0f);
  EXPECT_FALSE(bad.from_uv1);
  EXPECT_NE(bad.note.find("bad: TEXCOORD_1 leaves [0, 1]"), std::string::npos) << bad.note;
  EXPECT_THROW(Lightmaps(s,
                         [] {
                           LightmapOptions x;
                           x.atlas.texel_budget = 3;
                           return x;
                         }()),
               std::invalid_argument);
  EXPECT_THROW(Lightmaps(s,
                         [] {
                           LightmapOptions x;
                           x.atlas.texels_per_meter = -1;
                           return x;
                         }()),
               std::invalid_argument);
}

// The shooting pass's hit records (ShootOptions::record_hits) name the triangle and
// barycentrics each global photon landed on: they rebuild its position; the photons are the
// same as without them, and the caustic and shadow maps get none.
TEST(Lightmaps, HitRecordsRebuildThePhotonPositions) {
  Scene scene(two_rooms());
  ShootOptions o;
  o.global_photons = 20000;
  o.caustic_photons = 100;
  o.shadow_photons = 1000;
  o.quiet = true;
  ShootResult plain = shoot_photons(scene, o);
  o.record_hits = true;
  ShootResult with = shoot_photons(scene, o);
  ASSERT_EQ(with.global.hits.size(), with.global.photons.size());
  EXPECT_TRUE(with.caustic.hits.empty());
  EXPECT_TRUE(with.shadow.hits.empty());
  ASSERT_EQ(plain.global.photons.size(), with.global.photons.size());
  const SceneData& s = scene.data();
  for (size_t i = 0; i < with.global.photons.size(); ++i) {
    ASSERT_EQ(std::memcmp(&plain.global.photons[i], &with.global.photons[i], sizeof(Photon)), 0);
    const PhotonHit& h = with.global.hits[i];
    ASSERT_LT(h.prim, s.triangles.size());
    const Triangle& t = s.triangles[h.prim];
    Vec3 p = s.positions[t.v[0]] * (1 - h.b1 - h.b2) + s.positions[t.v[1]] * h.b1 +
             s.positions[t.v[2]] * h.b2;
    ASSERT_LT(length(p - with.global.photons[i].position), 1e-5f) << "photon " << i;
  }
}

TEST(Lightmaps, BakeIsIdenticalAtOneAndTwoThreads) {
  Scene scene(two_rooms());
  LightmapOptions o;
  o.atlas.texel_budget = 4096;
  o.filter_radius = 1;
  std::vector<std::vector<Color>> runs;
  for (int threads : {1, 2}) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    ShootResult shot = shoot(scene, 30000);
    Lightmaps maps(scene.data(), o);
    maps.bake(shot.global.photons, shot.global.hits);
    std::vector<Color> all;
    for (const LightmapGrid& g : maps.grids())
      for (const auto& v : g.value) all.insert(all.end(), v.begin(), v.end());
    runs.push_back(all);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t i = 0; i < runs[0].size(); ++i)
    ASSERT_TRUE(runs[0][i] == runs[1][i]) << "texel " << i;
}

// The lightmap method and pm's lightmap gather source against a 1024-spp path render of the
// diffuse Cornell box (32x32, 16 spp): the lightmap method's relMSE falls as photons grow and
// ends below 0.004; the gather source's stays below 0.003 (the path reference's own relMSE
// is about 4e-4). Fixed bounds: both methods are biased (density estimation, texel
// resolution), so there is no equality to test at an alpha; the bounds sit above the spread
// over seeds: over render seeds 3-6 (path reference 99-102) the lightmap method's relMSE went
// 0.0037-0.0041 -> 0.0015-0.0019 -> 0.0010-0.0014, the gather source's 0.0015-0.0017.
TEST(LightmapRender, LightmapMethodAndGatherSourceApproachPath) {
  Scene scene(load_gltf(test::scene_path("cornell-diffuse")));
  const Camera& cam = scene.data().cameras[0];
  RenderOptions ro;
  ro.method = Method::Path;
  ro.spp = 1024;
  ro.seed = 99;
  RenderResult ref = test::render_scene(scene, cam, 32, 32, ro);
  std::vector<double> errors;
  for (uint64_t photons : {50000u, 200000u, 800000u}) {
    RenderOptions o;
    o.method = Method::Lightmap;
    o.spp = 16;
    o.seed = 3;
    o.pm.global_photons = photons;
    o.pm.caustic_photons = 1000;
    o.pm.lightmap.atlas.texel_budget = 16384;
    RenderResult r = test::render_scene(scene, cam, 32, 32, o);
    errors.push_back(relative_mse(r.film, ref.film));
    std::printf("lightmap, %llu photons: relMSE %.5f\n", static_cast<unsigned long long>(photons),
                errors.back());
  }
  EXPECT_LT(errors[1], errors[0]);
  EXPECT_LT(errors[2], errors[1]);
  EXPECT_LT(errors[2], 0.004);
  RenderOptions g;
  g.method = Method::Pm;
  g.spp = 16;
  g.seed = 3;
  g.pm.global_photons = 200000;
  g.pm.caustic_photons = 1000;
  g.pm.gather_source = GatherSource::Lightmap;
  g.pm.lightmap.atlas.texel_budget = 16384;
  RenderResult r = test::render_scene(scene, cam, 32, 32, g);
  const double e = relative_mse(r.film, ref.film);
  std::printf("pm --gather-source lightmap: relMSE %.5f\n", e);
  EXPECT_LT(e, 0.003);
}

// Every shipped scene renders finite, non-negative and non-black with the lightmap method; in
// the furnaces (camera inside a closed emissive sphere of albedo a, exact radiance 1 / (1 - a)
// everywhere) the image mean over 4 seeds is within 2% (a = 0.5) and 4% (a = 0.95) of exact and
// passes a t-test against it (alpha = 0.01), with a standard error under 1% (measured 1.9999 +-
// 0.0015 and 19.993 +- 0.12).
TEST(LightmapRender, ShippedScenesAndFurnaces) {
  for (const char* name : {"cornell-box", "cornell-diffuse", "furnace-0.5", "furnace-0.95",
                           "furnace-glass", "glossy"}) {
    Scene scene(load_gltf(test::scene_path(name)));
    RenderOptions o;
    o.method = Method::Lightmap;
    o.spp = 2;
    o.pm.global_photons = 20000;
    o.pm.caustic_photons = 5000;
    o.pm.lightmap.atlas.texel_budget = 8192;
    RenderResult r = test::render_scene(scene, scene.data().cameras[0], 16, 16, o);
    double sum = 0;
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) {
        Color v = r.film.value(x, y);
        ASSERT_TRUE(is_finite(v)) << name << " pixel " << x << "," << y;
        ASSERT_GE(min_component(v), 0) << name << " pixel " << x << "," << y;
        sum += luminance(v);
      }
    EXPECT_GT(sum, 0) << name;
  }
  for (auto [name, exact, tol] :
       {std::tuple{"furnace-0.5", 2.0, 0.02}, std::tuple{"furnace-0.95", 20.0, 0.04}}) {
    Scene scene(load_gltf(test::scene_path(name)));
    std::vector<double> means;
    for (uint64_t seed = 0; seed < 4; ++seed) {
      RenderOptions o;
      o.method = Method::Lightmap;
      o.spp = 4;
      o.seed = seed;
      o.pm.global_photons = 200000;
      o.pm.caustic_photons = 1000;
      RenderResult r = test::render_scene(scene, scene.data().cameras[0], 16, 16, o);
      means.push_back(test::image_mean(r.film, 1));
    }
    test::MeanVar mv = test::mean_var(means);
    std::printf("%s: lightmap mean %.4f +- %.4f (exact %.1f)\n", name, mv.mean, mv.standard_error(),
                exact);
    EXPECT_NEAR(mv.mean / exact, 1.0, tol) << name;
    EXPECT_LT(mv.standard_error() / exact, 0.01) << name;
    EXPECT_GT(test::t_test_one_sample(means, exact), 0.01) << name;
  }
}

class LightmapCli : public ::testing::Test {
 protected:
  test::TempDir out_{"caustic-lightmap-out"}, cap_{"caustic-lightmap-cap"};
};

// caustic bake writes a glTF that the loader reads back: the same triangles, every one with
// TEXCOORD_1 in [0, 1], and each node's lightmap images beside it.
TEST_F(LightmapCli, BakeWritesASceneThatLoadsWithTexcoord1) {
  const std::string scene = test::scene_path("cornell-diffuse");
  const std::string gltf = (out_.path() / "baked.gltf").string();
  test::CommandResult r = test::run_caustic(
      {"bake", scene, "-o", gltf, "--photons", "20000", "--lightmap-texels", "4096", "-q"},
      cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  SceneData original = load_gltf(scene);
  testing::internal::CaptureStderr();
  SceneData baked = load_gltf(gltf);
  testing::internal::GetCapturedStderr();
  ASSERT_EQ(baked.triangles.size(), original.triangles.size());
  ASSERT_EQ(baked.meshes.size(), original.meshes.size());
  for (const Triangle& t : baked.triangles) {
    ASSERT_TRUE(t.has_uv1);
    for (uint32_t v : t.v) {
      EXPECT_GE(baked.uv1s[v].x, 0) << "vertex " << v;
      EXPECT_LE(baked.uv1s[v].x, 1) << "vertex " << v;
      EXPECT_GE(baked.uv1s[v].y, 0) << "vertex " << v;
      EXPECT_LE(baked.uv1s[v].y, 1) << "vertex " << v;
    }
  }
  ASSERT_EQ(baked.cameras.size(), original.cameras.size());
  double area_a = 0, area_b = 0;
  for (const Triangle& t : original.triangles) area_a += triangle_area(original, t);
  for (const Triangle& t : baked.triangles) area_b += triangle_area(baked, t);
  EXPECT_NEAR(area_b / area_a, 1.0, 1e-6);
  nlohmann::json doc = nlohmann::json::parse(test::slurp(gltf));
  int lightmaps = 0;
  for (const auto& node : doc["nodes"])
    if (node.contains("extras") && node["extras"].contains("caustic_lightmap")) {
      const auto& lm = node["extras"]["caustic_lightmap"];
      EXPECT_EQ(lm["texCoord"], 1);
      EXPECT_TRUE(fs::exists(out_.path() / lm["hdr"].get<std::string>()));
      const int tex = lm["texture"];
      const int img = doc["textures"][tex]["source"];
      EXPECT_TRUE(fs::exists(out_.path() / doc["images"][img]["uri"].get<std::string>()));
      ++lightmaps;
    }
  EXPECT_EQ(lightmaps, static_cast<int>(original.meshes.size()));
  // Baking the baked scene uses its TEXCOORD_1 (no note, same resolution rules).
  LightmapOptions o;
  o.atlas.texel_budget = 4096;
  Lightmaps again(baked, o);
  for (const MeshAtlas& m : again.atlas().meshes)
    EXPECT_TRUE(m.from_uv1) << m.name << ": " << m.note;
}

// Ideal mirrors and glass store no photons: their triangles get no texels (the budget goes to
// the diffuse meshes), and the baked scene gives them no TEXCOORD_1 and no lightmap.
TEST_F(LightmapCli, SpecularMeshesGetNoTexels) {
  const std::string scene = test::scene_path("cornell-box");
  SceneData original = load_gltf(scene);
  LightmapOptions o;
  o.atlas.texel_budget = 4096;
  Lightmaps maps(original, o);
  size_t lit_meshes = 0;
  for (size_t m = 0; m < maps.atlas().meshes.size(); ++m) {
    bool any_diffuse = false;
    for (const Triangle& t : original.triangles)
      if (t.mesh == m && !original.materials[t.material].is_specular()) any_diffuse = true;
    EXPECT_EQ(maps.atlas().meshes[m].width > 0, any_diffuse) << maps.atlas().meshes[m].name;
    lit_meshes += any_diffuse;
  }
  ASSERT_GT(lit_meshes, 0u);
  ASSERT_LT(lit_meshes, maps.atlas().meshes.size())
      << "the default scene has mirror and glass meshes";
  EXPECT_LE(maps.texels(), 4096u);
  EXPECT_GT(maps.texels(), 4096u / 2) << "the budget goes to the diffuse meshes";

  const std::string gltf = (out_.path() / "baked.gltf").string();
  test::CommandResult r = test::run_caustic(
      {"bake", scene, "-o", gltf, "--photons", "20000", "--lightmap-texels", "4096", "-q"},
      cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  testing::internal::CaptureStderr();
  SceneData baked = load_gltf(gltf);
  testing::internal::GetCapturedStderr();
  ASSERT_EQ(baked.triangles.size(), original.triangles.size());
  for (const Triangle& t : baked.triangles)
    EXPECT_EQ(t.has_uv1, !baked.materials[t.material].is_specular());
  nlohmann::json doc = nlohmann::json::parse(test::slurp(gltf));
  size_t lightmaps = 0;
  for (const auto& node : doc["nodes"])
    if (node.contains("extras") && node["extras"].contains("caustic_lightmap")) ++lightmaps;
  EXPECT_EQ(lightmaps, lit_meshes);
  for (const auto& image : doc["images"])
    EXPECT_TRUE(fs::exists(out_.path() / image["uri"].get<std::string>())) << image["uri"];
}

// A punctual light's light is in the lightmaps: lightmap mode takes it out of the file's lights
// (engines would add it again) into scene extras.caustic_baked_lights, which the loader reads
// back as the same light, and a bake of the baked file keeps it so; unlit mode keeps it a light.
TEST_F(LightmapCli, BakedPunctualLightsBecomeMetadataThatLoadsBack) {
  const std::string scene = test::scene_path("glossy");
  const SceneData original = load_gltf(scene);
  ASSERT_EQ(original.lights.size(), 1u);
  const PunctualLight& light = original.lights[0];
  auto bake = [&](const std::string& src, const std::string& name, const char* mode) {
    const std::string gltf = (out_.path() / name).string();
    test::CommandResult r =
        test::run_caustic({"bake", src, "-o", gltf, "--bake-mode", mode, "--photons", "20000",
                           "--lightmap-texels", "4096", "-q"},
                          cap_.path());
    EXPECT_EQ(r.status, 0) << r.err;
    return gltf;
  };
  const std::string first = bake(scene, "baked.gltf", "lightmap");
  const std::string again = bake(first, "again.gltf", "lightmap");
  for (const std::string& gltf : {first, again}) {
    nlohmann::json doc = nlohmann::json::parse(test::slurp(gltf));
    EXPECT_FALSE(doc.contains("extensions") && doc["extensions"].contains("KHR_lights_punctual"))
        << gltf;
    for (const auto& node : doc["nodes"]) EXPECT_FALSE(node.contains("extensions")) << node;
    const auto& baked = doc["scenes"][0]["extras"]["caustic_baked_lights"];
    ASSERT_EQ(baked.size(), 1u) << gltf;
    EXPECT_EQ(baked[0]["light"]["type"], "point");
    testing::internal::CaptureStderr();
    const SceneData loaded = load_gltf(gltf);
    testing::internal::GetCapturedStderr();
    ASSERT_EQ(loaded.lights.size(), 1u) << gltf;
    const PunctualLight& l = loaded.lights[0];
    EXPECT_EQ(l.kind, light.kind);
    EXPECT_EQ(l.name, light.name);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(l.position[c], light.position[c], 1e-6f) << gltf;
      EXPECT_NEAR(l.intensity[c], light.intensity[c], 1e-6f * light.intensity[c]) << gltf;
    }
  }
  nlohmann::json unlit = nlohmann::json::parse(test::slurp(bake(scene, "unlit.gltf", "unlit")));
  EXPECT_EQ(unlit["extensions"]["KHR_lights_punctual"]["lights"].size(), 1u);
  EXPECT_FALSE(unlit["scenes"][0].contains("extras") &&
               unlit["scenes"][0]["extras"].contains("caustic_baked_lights"));
}

// A scene far from the world origin (the loader moves it to render space): the baked file puts
// it back where it was, the node translations holding the origin in double.
TEST_F(LightmapCli, BakeOfAFarSceneKeepsItsWorldPlacement) {
  const std::string scene =
      std::string(CAUSTIC_SOURCE_DIR) + "/scenes/hard/cornell-far-1e5/cornell-far-1e5.gltf";
  const SceneData original = load_gltf(scene);
  ASSERT_GT(std::fabs(original.origin.x), 1e4) << "the case is far from the origin";
  const std::string gltf = (out_.path() / "far.gltf").string();
  test::CommandResult r = test::run_caustic(
      {"bake", scene, "-o", gltf, "--photons", "20000", "--lightmap-texels", "4096", "-q"},
      cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  testing::internal::CaptureStderr();
  const SceneData baked = load_gltf(gltf);
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(baked.origin.x, original.origin.x);
  EXPECT_EQ(baked.origin.y, original.origin.y);
  EXPECT_EQ(baked.origin.z, original.origin.z);
  ASSERT_EQ(baked.triangles.size(), original.triangles.size());
  ASSERT_EQ(baked.cameras.size(), original.cameras.size());
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(baked.cameras[0].position[c], original.cameras[0].position[c], 1e-5f);
  // Same triangles in the same order (the writer groups by material within each mesh, as the
  // source's primitives were): compare their render-space centroids.
  double worst = 0;
  for (size_t i = 0; i < baked.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      Vec3 a, b;
      for (uint32_t v : original.triangles[i].v) a = a + original.positions[v];
      for (uint32_t v : baked.triangles[i].v) b = b + baked.positions[v];
      worst = std::max(worst, double(std::fabs(a[k] - b[k])) / 3);
    }
  EXPECT_LT(worst, 1e-5) << "metres";
}

TEST_F(LightmapCli, MapsWritesOneLightmapPerMesh) {
  test::CommandResult r = test::run_caustic(
      {"maps", test::scene_path("cornell-diffuse"), "--out", (out_.path() / "m").string(),
       "--photons", "5000", "--caustic-photons", "0", "--shadow-photons", "0", "--width", "16",
       "--spp", "1", "--lightmap-texels", "2048", "-q"},
      cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(test::slurp(out_.path() / "m" / "maps.json"));
  ASSERT_EQ(j["lightmaps"]["meshes"].size(), 4u);
  for (const auto& m : j["lightmaps"]["meshes"]) {
    Image im = read_image((out_.path() / "m" / m["file"].get<std::string>()).string());
    EXPECT_EQ(im.width, m["width"].get<int>());
    EXPECT_EQ(im.channels.size(), 14u);
  }
  EXPECT_EQ(j["lightmaps"]["photons_baked"].get<uint64_t>(),
            j["maps"]["global"]["stored"].get<uint64_t>());
}

TEST_F(LightmapCli, BadFlagsFailWithOneLineAndNoOutput) {
  const std::string gltf = (out_.path() / "baked.gltf").string();
  const std::vector<std::vector<std::string>> cases = {
      {"bake", "-o", gltf, "--lightmap-texels", "3"},
      {"bake", "-o", gltf, "--lightmap-texels-per-meter", "-1"},
      {"bake", "-o", gltf, "--photons", "0"},
      {"bake", "-o", (out_.path() / "baked.exr").string()},
      {"bake", "-o", (out_.path() / "missing" / "baked.gltf").string()},
      {"bake", "tests/data/bad/nan-position.gltf", "-o", gltf},
      {"render", "-o", (out_.path() / "x.exr").string(), "--gather-source", "radiance"},
      {"render", "-o", (out_.path() / "x.exr").string(), "--method", "path", "--gather-source",
       "lightmap"},
      {"render", "-o", (out_.path() / "x.exr").string(), "--method", "lightmap",
       "--lightmap-filter", "9"},
      {"render", "-o", (out_.path() / "x.exr").string(), "--method", "lightmaps"},
  };
  for (const auto& c : cases) {
    test::CommandResult r = test::run_caustic(c, cap_.path());
    EXPECT_EQ(r.status, 2) << c[1] << " " << c.back() << ": " << r.err;
    ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("caustic: error: ", 0), 0u) << r.err;
    EXPECT_TRUE(fs::is_empty(out_.path())) << r.err;
  }
}

}  // namespace
}  // namespace caustic
