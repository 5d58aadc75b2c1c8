// Builds small SceneData values in code for tests that must not depend on the loader.
#pragma once

#include "core/scene_data.h"

namespace caustic::test {

/// Adds a quad (two triangles, counter-clockwise seen from the side its normal points to)
/// with corners p, p + a, p + a + b, p + b; the normal is normalize(a x b).
inline void add_quad(SceneData& s, Vec3 p, Vec3 a, Vec3 b, uint32_t material) {
  uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (Vec3 q : {p, p + a, p + a + b, p + b}) {
    s.positions.push_back(q);
    s.normals.push_back({});
    s.uvs.push_back({});
  }
  s.triangles.push_back({{base, base + 1, base + 2}, material, false, false});
  s.triangles.push_back({{base, base + 2, base + 3}, material, false, false});
}

inline Material lambert(Color albedo, Color emission = {}) {
  Material m;
  m.kind = MaterialKind::Lambertian;
  m.base_color = albedo;
  m.emission = emission;
  return m;
}

inline Camera camera_at(Vec3 pos, Vec3 target, float yfov = 0.8f) {
  Camera c;
  c.name = "camera";
  c.position = pos;
  c.forward = normalize(target - pos);
  Vec3 up_hint = std::fabs(c.forward.y) > 0.99f ? Vec3(0, 0, 1) : Vec3(0, 1, 0);
  c.right = normalize(cross(c.forward, up_hint));
  c.up = cross(c.right, c.forward);
  c.yfov = yfov;
  return c;
}

}  // namespace caustic::test
