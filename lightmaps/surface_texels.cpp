#include "lightmaps/surface_texels.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace caustic {

namespace {

/// The point of triangle t (texel units) nearest to p, as barycentrics (b0, b1, b2), with
/// its squared distance.
struct Nearest {
  float b[3];
  float distance2;
};

Nearest nearest_on_triangle(const std::array<Vec2, 3>& t, Vec2 p) {
  auto sub = [](Vec2 a, Vec2 b) { return Vec2{a.x - b.x, a.y - b.y}; };
  auto cross2 = [](Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; };
  const float area = cross2(sub(t[1], t[0]), sub(t[2], t[0]));
  if (std::fabs(area) > 0) {
    const float b1 = cross2(sub(p, t[0]), sub(t[2], t[0])) / area;
    const float b2 = cross2(sub(t[1], t[0]), sub(p, t[0])) / area;
    if (b1 >= 0 && b2 >= 0 && b1 + b2 <= 1) return {{1 - b1 - b2, b1, b2}, 0};
  }
  Nearest best{{1, 0, 0}, std::numeric_limits<float>::infinity()};
  for (int e = 0; e < 3; ++e) {  // the nearest point on each edge
    const Vec2 a = t[size_t(e)], b = t[size_t((e + 1) % 3)], ab = sub(b, a), ap = sub(p, a);
    const float len2 = ab.x * ab.x + ab.y * ab.y;
    const float s = len2 > 0 ? std::clamp((ap.x * ab.x + ap.y * ab.y) / len2, 0.0f, 1.0f) : 0.0f;
    const Vec2 q{a.x + s * ab.x, a.y + s * ab.y}, d = sub(p, q);
    const float d2 = d.x * d.x + d.y * d.y;
    if (d2 < best.distance2) {
      best = {{0, 0, 0}, d2};
      best.b[e] = 1 - s;
      best.b[(e + 1) % 3] = s;
    }
  }
  return best;
}

Color albedo_at(const SceneData& scene, const Triangle& tri, const float b[3]) {
  const Material& m = scene.materials[tri.material];
  if (m.base_color_texture < 0 || !tri.has_uvs) return m.base_color;
  Vec2 uv{0, 0};
  for (int k = 0; k < 3; ++k) {
    uv.x += b[k] * scene.uvs[tri.v[size_t(k)]].x;
    uv.y += b[k] * scene.uvs[tri.v[size_t(k)]].y;
  }
  return m.base_color * scene.textures[size_t(m.base_color_texture)].lookup(uv);
}

}  // namespace

SurfaceTexels surface_texels(const Lightmaps& maps, const SceneData& scene, size_t mesh) {
  const LightmapGrid& g = maps.grids().at(mesh);
  const LightmapAtlas& atlas = maps.atlas();
  const size_t n = size_t(g.width) * size_t(g.height);
  SurfaceTexels out{std::vector<Color>(n), std::vector<Color>(n)};
  std::vector<float> best(n, std::numeric_limits<float>::infinity());
  // Texels around a chart (padding and dilation rings) take its nearest triangle too.
  const float reach = 6;
  for (uint32_t ti : atlas.meshes.at(mesh).triangles) {
    const auto& t = atlas.tri_texel[ti];
    const int32_t chart = int32_t(atlas.tri_chart[ti]);
    const float x0 = std::min({t[0].x, t[1].x, t[2].x}) - reach,
                x1 = std::max({t[0].x, t[1].x, t[2].x}) + reach;
    const float y0 = std::min({t[0].y, t[1].y, t[2].y}) - reach,
                y1 = std::max({t[0].y, t[1].y, t[2].y}) + reach;
    for (int y = std::max(0, int(std::floor(y0))); y < std::min(g.height, int(std::ceil(y1))); ++y)
      for (int x = std::max(0, int(std::floor(x0))); x < std::min(g.width, int(std::ceil(x1)));
           ++x) {
        const size_t i = g.index(x, y);
        if (g.owner[i] != chart) continue;
        const Nearest q = nearest_on_triangle(t, {float(x) + 0.5f, float(y) + 0.5f});
        if (!(q.distance2 < best[i])) continue;
        best[i] = q.distance2;
        const Triangle& tri = scene.triangles[ti];
        out.albedo[i] = albedo_at(scene, tri, q.b);
        out.emission[i] = scene.materials[tri.material].emission;
      }
  }
  return out;
}

Image lit_texels(const Lightmaps& maps, const SceneData& scene, size_t mesh) {
  const LightmapGrid& g = maps.grids().at(mesh);
  const SurfaceTexels s = surface_texels(maps, scene, mesh);
  Image im;
  im.width = g.width;
  im.height = g.height;
  im.channels = {"R", "G", "B"};
  im.pixels.resize(s.albedo.size() * 3);
  for (size_t t = 0; t < s.albedo.size(); ++t) {
    const Color l = s.emission[t] + s.albedo[t] * g.value[0][t] * kInvPi;
    for (int c = 0; c < 3; ++c) im.pixels[t * 3 + size_t(c)] = l[c];
  }
  return im;
}

}  // namespace caustic
