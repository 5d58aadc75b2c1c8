// Materials as the scene describes them (see docs/scene-conventions.md for the glTF mapping).
#pragma once

#include <string>

#include "core/math.h"

namespace caustic {

enum class MaterialKind : uint8_t {
  Lambertian,  // D: albedo = base_color (x texture)
  Mirror,      // S: ideal reflection, reflectance = base_color, constant over angle
  Dielectric,  // S: smooth glass, exact Fresnel, index `ior`, transmission tinted by base_color
  Glossy,      // D: glTF metallic-roughness with GGX (alpha = roughness^2)
};

/// A texture reference's KHR_texture_transform: uv' = (m[0] u + m[1] v + m[2],
/// m[3] u + m[4] v + m[5]) (offset, rotation and scale in glTF's order); identity by default.
struct UvTransform {
  float m[6] = {1, 0, 0, 0, 1, 0};
  Vec2 point(Vec2 uv) const {
    return {m[0] * uv.x + m[1] * uv.y + m[2], m[3] * uv.x + m[4] * uv.y + m[5]};
  }
  Vec2 vector(Vec2 d) const { return {m[0] * d.x + m[1] * d.y, m[3] * d.x + m[4] * d.y}; }
};

struct Material {
  std::string name;
  MaterialKind kind = MaterialKind::Lambertian;
  Color base_color{0.8f, 0.8f, 0.8f};
  int base_color_texture = -1;  // index into SceneData::textures, or -1
  UvTransform base_color_uv;
  /// glTF metallicRoughnessTexture (linear; G scales roughness, B metallic), or -1.
  int metallic_roughness_texture = -1;
  UvTransform metallic_roughness_uv;
  /// glTF normalTexture (linear, tangent space: R +u, G up = -v, B out), its scale, or -1.
  int normal_texture = -1;
  UvTransform normal_uv;
  float normal_scale = 1;
  /// The glTF material this one was made from (-1: itself). The loader makes one material per
  /// triangle of an emissive-textured material, its emission the texture's mean over the
  /// triangle.
  int source = -1;
  float metallic = 0, roughness = 1, ior = 1.5f;
  Color emission{0, 0, 0};  // emitted radiance, W sr^-1 m^-2, front face only

  /// Heckbert's S: an ideal (delta) reflector or refractor.
  bool is_specular() const {
    return kind == MaterialKind::Mirror || kind == MaterialKind::Dielectric;
  }
  bool is_emissive() const { return !is_black(emission); }
};

}  // namespace caustic
