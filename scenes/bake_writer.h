// Writes a copy of a glTF scene with baked lightmaps bound through its materials (caustic
// bake), as a file the Khronos glTF Validator passes with no error, warning or info about what
// it writes: every mesh instance becomes a world-space mesh with TEXCOORD_1 (its lightmap atlas
// coordinates) on a node of its own; cameras and lights keep their world placement on nodes of
// their own (in lightmap mode the punctual lights, whose light the lightmaps hold, become scene
// extras.caustic_baked_lights, which the loader reads back); nothing unused is left behind. See
// docs/lightmaps.md ("Output").
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/scene_data.h"

namespace caustic {

/// How the lightmaps reach a viewer.
///  - Lightmap: each lit material keeps its glTF material and gains the MOZ_lightmap extension
///    (the lightmap texture on TEXCOORD_1, `intensity` = the factor that turns the decoded
///    texel into irradiance in W m^-2), the convention of three.js-based engines.
///  - Unlit: each lit mesh gets a KHR_materials_unlit material whose base colour texture (on
///    TEXCOORD_0, which then holds the lightmap coordinates) holds the lit result, emission +
///    albedo x irradiance / pi: what any viewer shows, at the price of view-independent shading.
enum class BakeMode { Lightmap, Unlit };
BakeMode parse_bake_mode(const std::string& name);  // "lightmap" | "unlit"; std::invalid_argument
const char* bake_mode_name(BakeMode mode);

/// One mesh instance's lightmap files (relative to the output .gltf's folder).
struct BakedLightmap {
  /// 8-bit sRGB texture engines read. Lightmap mode: E / (pi * scale); unlit mode: the lit
  /// radiance (W m^-2 sr^-1, clamped to 1).
  std::string png;
  float scale = 1;       // lightmap mode: irradiance / pi = scale * srgb_decode(png), W m^-2 sr^-1
  std::string exr;       // front-side irradiance, W m^-2, linear float
  std::string exr_back;  // back-side irradiance (empty: no light arrived on the back)
};

struct BakeOutput {
  BakeMode mode = BakeMode::Lightmap;
  std::vector<std::array<Vec2, 3>> tri_uv1;  // per scene triangle, lightmap coordinates in [0, 1]
  std::vector<BakedLightmap> meshes;         // per mesh instance (SceneData::meshes order)
  std::string generator;                     // asset.generator ("caustic 0.9.0 (git ...)")
};

/// Re-reads `source` (already loaded into `scene` by load_gltf) and writes `out_path` (.gltf,
/// buffers and the source's binary-chunk images embedded as data URIs) atomically. Images the
/// source references by relative path are copied beside the output when its folder differs.
/// Throws std::runtime_error.
void write_baked_gltf(const std::string& source, const SceneData& scene, const BakeOutput& bake,
                      const std::string& out_path);

}  // namespace caustic
