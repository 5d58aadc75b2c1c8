// Textures. Normal maps tilt the shading normal as glTF's tangent space says (scalar and
// four-lane hit records alike). Filtering through OpenImageIO's TextureSystem: the footprint a hit
// gets is the pixel's (analytic on a plane, facing and tilted), a filtered lookup averages the
// texels under its footprint and reads single texels with none, and on a checkerboard plane seen at
// grazing angles the MIP-mapped image at 1 and 4 samples per pixel is closer to a 1024-sample
// reference than the bilinear one (the measurement of docs/textures.md; 16 spp is printed, not
// asserted).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/oiio.h"
#include "render_util.h"
#include "scene_builder.h"

namespace caustic {
namespace {

/// A checkerboard of `checks` x `checks` squares, each `texels` texels wide, values 0.05 / 0.95.
Texture checkerboard(int checks, int texels) {
  Texture t;
  t.name = "checkerboard";
  t.width = t.height = checks * texels;
  t.texels.resize(size_t(t.width) * size_t(t.height));
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x)
      t.texels[size_t(y) * size_t(t.width) + size_t(x)] =
          Color((x / texels + y / texels) % 2 ? 0.95f : 0.05f);
  return t;
}

/// A textured quad p, p + a, p + a + b, p + b with TEXCOORD_0 (0, 0) .. (repeat, repeat).
SceneData textured_plane(Vec3 p, Vec3 a, Vec3 b, float repeat, Texture texture) {
  SceneData s;
  Material m = test::lambert(Color(1.0f));
  m.base_color_texture = 0;
  s.materials.push_back(m);
  s.textures.push_back(std::move(texture));
  test::add_quad(s, p, a, b, 0);
  const Vec2 uv[4] = {{0, 0}, {repeat, 0}, {repeat, repeat}, {0, repeat}};
  for (int k = 0; k < 4; ++k) s.uvs[size_t(k)] = uv[k];
  for (Triangle& t : s.triangles) t.has_uvs = true;
  return s;
}

TEST(Textures, FootprintIsThePixelOnTheSurface) {
  // A 2 m plane at z = 0 seen straight on from 3 m: a pixel of a 100-pixel-high image at yfov
  // 0.8 is 2 tan(0.4) / 100 x 3 m wide; the texture spans u 0..1 over 2 m.
  const float yfov = 0.8f, dist = 3, pixel = 2 * std::tan(yfov / 2) / 100 * dist;
  Scene facing(textured_plane({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, 1, checkerboard(2, 2)));
  const Camera cam = test::camera_at({0, 0, dist}, {0, 0, 0}, yfov);
  facing.filter_textures(cam, 100, 1);
  auto hit = facing.intersect({cam.position, cam.forward, kInf});
  ASSERT_TRUE(hit);
  const auto [dx, dy] = facing.uv_footprint(*hit);
  EXPECT_NEAR(std::hypot(dx.x, dx.y), pixel / 2, 1e-4 * pixel);
  EXPECT_NEAR(std::hypot(dy.x, dy.y), pixel / 2, 1e-4 * pixel);
  EXPECT_NEAR(dx.x * dy.x + dx.y * dy.y, 0, 1e-6f);  // orthogonal axes
  // 16 spp: the footprint shrinks by 1/sqrt(16), down to 1/8 at 64 spp and more.
  facing.filter_textures(cam, 100, 16);
  EXPECT_NEAR(std::hypot(facing.uv_footprint(*hit).first.x, facing.uv_footprint(*hit).first.y),
              pixel / 8, 1e-4 * pixel);
  // Tilted by 60 degrees about x: the vertical axis stretches by 1 / cos 60 = 2.
  const float c = 0.5f, s = std::sqrt(3.0f) / 2;
  Scene tilted(textured_plane({-1, -c, -s}, {2, 0, 0}, {0, 2 * c, 2 * s}, 1, checkerboard(2, 2)));
  tilted.filter_textures(cam, 100, 1);
  hit = tilted.intersect({cam.position, cam.forward, kInf});
  ASSERT_TRUE(hit);
  const auto [tx, ty] = tilted.uv_footprint(*hit);
  EXPECT_NEAR(std::hypot(tx.x, tx.y), pixel / 2, 1e-3 * pixel);
  EXPECT_NEAR(std::hypot(ty.x, ty.y), pixel / 2 / c, 1e-3 * pixel);
}

TEST(Textures, FilteredLookupAveragesItsFootprint) {
  Texture t = checkerboard(32, 1);  // 32 x 32 texels, one per check
  t.make_filtered();
  ASSERT_TRUE(t.filtered());
  EXPECT_TRUE(oiio_loaded());
  // No footprint: the texel itself, as the bilinear lookup at texel centres.
  for (int i = 0; i < 8; ++i) {
    const Vec2 uv{(float(i) + 0.5f) / 32, (float(3 * i % 32) + 0.5f) / 32};
    EXPECT_NEAR(t.lookup(uv, {0, 0}, {0, 0}).x, t.lookup(uv).x, 1e-3f) << i;
  }
  // A footprint of 8 x 8 texels: the mean of the checks, 0.5 (the bilinear lookup reads 0.05
  // or 0.95).
  for (int i = 0; i < 8; ++i) {
    const Vec2 uv{(float(i) + 0.5f) / 32, (float(5 * i % 32) + 0.5f) / 32};
    EXPECT_NEAR(t.lookup(uv, {8.0f / 32, 0}, {0, 8.0f / 32}).x, 0.5f, 0.03f) << i;
    EXPECT_GT(std::fabs(t.lookup(uv).x - 0.5f), 0.4f) << i;
  }
}

TEST(Textures, NormalMapTiltsTheShadingNormal) {
  // A 2 m quad in the z = 0 plane facing +z; TEXCOORD_0 u runs along +x, v along -y (glTF's v
  // points down the image, so world +y is the texture's up, where a normal map's G points).
  // A directional light straight down -z: raycast (first hits, scalar hit records) and path
  // at depth 1 (the four-lane hit records) both give albedo / pi x E x cos(ns, light).
  struct Case {
    Color texel;
    float scale;
    Vec3 ns;
  };
  const float s30 = 0.5f, c30 = std::sqrt(3.0f) / 2;
  for (const Case& c :
       {Case{Color(0.5f, 0.5f, 1.0f), 1, {0, 0, 1}},
        Case{Color(0.5f + 0.5f * s30, 0.5f, 0.5f + 0.5f * c30), 1, {s30, 0, c30}},
        Case{Color(0.5f, 0.5f + 0.5f * s30, 0.5f + 0.5f * c30), 1, {0, s30, c30}},
        Case{Color(0.5f + 0.25f * s30, 0.5f, 0.5f + 0.5f * c30), 2, {s30, 0, c30}}}) {
    SceneData data;
    Material m = test::lambert(Color(0.6f));
    m.normal_texture = 0;
    m.normal_scale = c.scale;
    data.materials.push_back(m);
    Texture t;
    t.name = "normals";
    t.width = t.height = 1;
    t.texels = {c.texel};
    data.textures.push_back(t);
    test::add_quad(data, {-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, 0);
    const Vec2 uv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    for (int k = 0; k < 4; ++k) data.uvs[size_t(k)] = uv[k];
    for (Triangle& tri : data.triangles) tri.has_uvs = true;
    PunctualLight sun;
    sun.kind = PunctualKind::Directional;
    sun.direction = {0, 0, -1};
    sun.intensity = Color(2.0f);
    data.lights.push_back(sun);
    const Camera cam = test::camera_at({0.1f, 0.2f, 3}, {0.1f, 0.2f, 0}, 0.1f);
    data.cameras = {cam};
    Scene scene(std::move(data));
    auto hit = scene.intersect({cam.position, cam.forward, kInf});
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->ns.x, c.ns.x, 1e-4f) << c.texel.x << " " << c.texel.y;
    EXPECT_NEAR(hit->ns.y, c.ns.y, 1e-4f) << c.texel.x << " " << c.texel.y;
    EXPECT_NEAR(hit->ns.z, c.ns.z, 1e-4f) << c.texel.x << " " << c.texel.y;
    const double expected = 0.6 * kInvPi * 2 * c.ns.z;
    for (Method method : {Method::Raycast, Method::Path}) {
      RenderOptions o;
      o.method = method;
      o.max_depth = 1;
      o.spp = 4;
      const Film f = test::render_scene(scene, cam, 4, 4, o).film;
      EXPECT_NEAR(test::image_mean(f, 0), expected, 1e-3 * expected)
          << method_name(method) << " " << c.texel.x << " " << c.texel.y;
    }
  }
}

double mse(const Film& a, const Film& b) {
  double s = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const Color d = a.value(x, y) - b.value(x, y);
      s += dot(d, d) / 3;
    }
  return s / (a.width() * a.height());
}

TEST(Textures, MipMappingBeatsBilinearAtGrazingAngles) {
  // A 40 m floor with 400 x 400 checks (10 cm each) seen from 0.5 m above it: the far half of
  // the image is at grazing angles, where many checks fall into one pixel. Lit by a
  // directional light; raycast (emission and direct light at the first hit) keeps the test to
  // the texture: the exact image is the pixel average of the lit albedo.
  SceneData data = textured_plane({-20, 0, -40}, {0, 0, 40}, {40, 0, 0}, 100, checkerboard(4, 4));
  PunctualLight sun;
  sun.kind = PunctualKind::Directional;
  sun.direction = normalize(Vec3(0.3f, -1, -0.2f));
  sun.intensity = Color(3.0f);
  data.lights.push_back(sun);
  const Camera cam = test::camera_at({0, 0.5f, 0}, {0, 0.1f, -4}, 0.6f);
  const int w = 64, h = 48;
  RenderOptions o;
  o.method = Method::Raycast;
  auto render_with = [&](bool filtered, uint32_t spp, uint64_t seed) {
    Scene scene{SceneData(data)};
    if (filtered) scene.filter_textures(cam, h, spp);
    o.spp = spp;
    o.seed = seed;
    return test::render_scene(scene, cam, w, h, o).film;
  };
  const Film reference = render_with(false, 1024, 99);
  for (uint32_t spp : {1u, 4u, 16u}) {
    double mip = 0, bilinear = 0;
    for (uint64_t seed = 0; seed < 3; ++seed) {
      mip += mse(render_with(true, spp, seed), reference) / 3;
      bilinear += mse(render_with(false, spp, seed), reference) / 3;
    }
    std::printf(
        "grazing checkerboard, %u spp against 1024 spp bilinear: MSE footprint %.4g, "
        "bilinear %.4g (ratio %.3f)\n",
        spp, mip, bilinear, mip / bilinear);
    if (spp <= 4) {
      EXPECT_LT(mip, 0.5 * bilinear) << spp << " spp";
    }
  }
}

}  // namespace
}  // namespace caustic
