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

struct Material {
  std::string name;
  MaterialKind kind = MaterialKind::Lambertian;
  Color base_color{0.8f, 0.8f, 0.8f};
  int base_color_texture = -1;  // index into SceneData::textures, or -1
  float metallic = 0, roughness = 1, ior = 1.5f;
  Color emission{0, 0, 0};  // emitted radiance, W sr^-1 m^-2, front face only

  /// Heckbert's S: an ideal (delta) reflector or refractor.
  bool is_specular() const {
    return kind == MaterialKind::Mirror || kind == MaterialKind::Dielectric;
  }
  bool is_emissive() const { return !is_black(emission); }
};

}  // namespace caustic
