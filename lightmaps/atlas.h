// Lightmap atlases: one texel grid per mesh instance, with every non-specular triangle placed
// in it (ideal mirrors and glass store no photons, so they get no texels). A mesh
// with a usable TEXCOORD_1 keeps it; otherwise its triangles are grouped into charts
// (connected, coplanar regions), each projected onto its plane at the chosen texel density and
// packed into the grid with a ring of padding texels. See docs/lightmaps.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/scene_data.h"

namespace caustic {

struct AtlasOptions {
  /// Texels per metre along a surface; 0 = derived from texel_budget.
  float texels_per_meter = 0;
  /// Total texels of all atlases (padding included) when texels_per_meter is 0.
  uint64_t texel_budget = 65536;
  /// Texels between a chart's covered texels and its neighbour's (on each side).
  int padding = 1;
  /// Largest width or height of one mesh's atlas.
  int max_resolution = 4096;
  void validate() const;  // throws std::invalid_argument
};

inline constexpr uint64_t kMaxTexelBudget = uint64_t(1) << 28;
/// LightmapAtlas::tri_chart of a triangle that has no texels (an ideal specular one).
inline constexpr uint32_t kNoChart = UINT32_MAX;

/// One mesh instance's grid.
struct MeshAtlas {
  std::string name;
  int width = 0, height = 0;
  bool from_uv1 = false;            // the file's TEXCOORD_1, else automatic charts
  uint32_t charts = 0;              // charts in this atlas
  double area = 0;                  // surface area of the mesh's non-specular triangles, m^2
  std::vector<uint32_t> triangles;  // its non-specular scene triangle indices, ascending
  std::string note;                 // why TEXCOORD_1 was not used, when it was present
};

struct LightmapAtlas {
  std::vector<MeshAtlas> meshes;
  /// Per scene triangle: its mesh, its chart (global index; kNoChart for ideal specular ones),
  /// and its corners in texel units of its mesh's grid ((0, 0) = the top-left corner of texel
  /// (0, 0); x right, y down).
  std::vector<uint32_t> tri_mesh, tri_chart;
  std::vector<std::array<Vec2, 3>> tri_texel;
  float texels_per_meter = 0;  // automatic charts' density (TEXCOORD_1 meshes: their own)
  uint64_t texels() const {
    uint64_t n = 0;
    for (const MeshAtlas& m : meshes) n += uint64_t(m.width) * m.height;
    return n;
  }
};

/// Builds the atlases of every mesh instance of `scene`. Throws std::invalid_argument for
/// invalid options.
LightmapAtlas build_atlas(const SceneData& scene, const AtlasOptions& options);

}  // namespace caustic
