// Writes a copy of a glTF scene with baked lightmaps attached (caustic bake): every mesh
// instance becomes a world-space mesh with TEXCOORD_1 (its lightmap atlas coordinates) and a
// node whose extras name its lightmap images. See docs/lightmaps.md ("The bake output").
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/scene_data.h"

namespace caustic {

/// One mesh instance's lightmap files (relative to the output .gltf's folder).
struct BakedLightmap {
  std::string png;  // 8-bit sRGB of E / (pi * scale): the texture real-time engines read
  float scale = 1;  // linear value = scale * srgb_decode(png): W m^-2 sr^-1 for a white surface
  std::string exr;  // front-side irradiance, W m^-2, linear float
  std::string exr_back;  // back-side irradiance (empty: no light arrived on the back)
};

struct BakeOutput {
  std::vector<std::array<Vec2, 3>> tri_uv1;  // per scene triangle, lightmap coordinates in [0, 1]
  std::vector<BakedLightmap> meshes;         // per mesh instance (SceneData::meshes order)
};

/// Re-reads `source` (already loaded into `scene` by load_gltf) and writes `out_path` (.gltf,
/// buffers embedded) atomically. Images the source references by relative path are copied
/// beside the output when its folder differs. Throws std::runtime_error.
void write_baked_gltf(const std::string& source, const SceneData& scene, const BakeOutput& bake,
                      const std::string& out_path);

}  // namespace caustic
