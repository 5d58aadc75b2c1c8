#include "core/digest.h"

#include <cstdio>

namespace caustic {

namespace {

void add(Fnv64& h, Vec3 v) {
  h.value(v.x);
  h.value(v.y);
  h.value(v.z);
}
void add(Fnv64& h, Vec2 v) {
  h.value(v.x);
  h.value(v.y);
}

}  // namespace

uint64_t scene_digest(const SceneData& s, bool cameras) {
  Fnv64 h;
  h.value(static_cast<uint64_t>(s.positions.size()));
  for (Vec3 p : s.positions) add(h, p);
  for (Vec3 n : s.normals) add(h, n);
  for (Vec2 uv : s.uvs) add(h, uv);
  h.value(static_cast<uint64_t>(s.uv1s.size()));
  for (Vec2 uv : s.uv1s) add(h, uv);
  h.value(static_cast<uint64_t>(s.triangles.size()));
  for (const Triangle& t : s.triangles) {
    for (uint32_t v : t.v) h.value(v);
    h.value(t.material);
    h.value(t.has_normals);
    h.value(t.has_uvs);
    h.value(t.has_uv1);
    h.value(t.mesh);
  }
  h.value(static_cast<uint64_t>(s.materials.size()));
  for (const Material& m : s.materials) {
    h.value(m.kind);
    add(h, m.base_color);
    h.value(m.base_color_texture);
    h.value(m.metallic);
    h.value(m.roughness);
    h.value(m.ior);
    add(h, m.emission);
  }
  h.value(static_cast<uint64_t>(s.textures.size()));
  for (const Texture& t : s.textures) {
    h.value(t.width);
    h.value(t.height);
    for (Color c : t.texels) add(h, c);
  }
  h.value(static_cast<uint64_t>(s.lights.size()));
  for (const PunctualLight& l : s.lights) {
    h.value(l.kind);
    add(h, l.position);
    add(h, l.direction);
    add(h, l.intensity);
    h.value(l.inner_cone);
    h.value(l.outer_cone);
  }
  add(h, s.background);
  h.value(s.origin.x);
  h.value(s.origin.y);
  h.value(s.origin.z);
  if (cameras) {
    h.value(static_cast<uint64_t>(s.cameras.size()));
    for (const Camera& c : s.cameras) {
      h.text(c.name);
      add(h, c.position);
      add(h, c.right);
      add(h, c.up);
      add(h, c.forward);
      h.value(c.yfov);
      h.value(c.aspect);
    }
  }
  return h.digest();
}

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace caustic
