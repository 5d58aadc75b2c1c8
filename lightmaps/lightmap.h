// Lightmaps: the second storage of the shooting pass. Each mesh instance has a texel grid
// (lightmaps/atlas.h) whose texels know, before any photon is traced, the surface area they
// cover. Baking adds every global-map photon's power to the texel it landed in, on the side of
// the surface it arrived from; irradiance = power / area. Texels that cover too little of a
// chart are merged into a neighbour, and the texels around charts are filled by dilation, so
// that bilinear lookups read only texels of the query's own chart. See docs/lightmaps.md.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/film.h"
#include "core/scene_data.h"
#include "lightmaps/atlas.h"
#include "photon/photon.h"
#include "photon/shoot.h"

namespace caustic {

/// What a texel holds. Full: every global-map photon (direct, caustic and indirect: the total
/// irradiance, what radiance photons estimate). Indirect: only photons with neither kDirect nor
/// kCaustic, i.e. paths L (S|D)* D S* x, which is what a first-hit estimator that samples the
/// lights and reads the caustic map still lacks.
enum class LightmapLayer : uint8_t { Full = 0, Indirect = 1 };

struct LightmapOptions {
  AtlasOptions atlas;
  /// A texel covering less than this fraction of itself shares the estimate of its best-covered
  /// neighbour in the same chart (pooling photons and area), so that no estimate divides by a
  /// sliver of area. In (0, 1].
  float min_coverage = 0.25f;
  /// Rings of empty texels around charts filled by dilation, 1..64.
  int dilation = 4;
  /// Noise filter after baking, 0..8 texels: a texel's estimate becomes the power over the area
  /// of the valid texels of its own chart within this many texels (a (2r+1)^2 box), i.e. a
  /// density estimate over a larger window. 0 = the texel's own photons only.
  int filter_radius = 0;
  void validate() const;  // throws std::invalid_argument
};

/// Texel states (the validity mask).
namespace texel_state {
inline constexpr uint8_t kEmpty = 0;    // no chart covers it and dilation did not reach it
inline constexpr uint8_t kValid = 1;    // holds its own estimate (its area plus any merged texels')
inline constexpr uint8_t kMerged = 2;   // covered, but too little: uses a neighbour's estimate
inline constexpr uint8_t kDilated = 3;  // not covered: the mean of its chart's neighbours
}  // namespace texel_state

struct LightmapGrid {
  int width = 0, height = 0;
  std::vector<float> area;         // m^2 of surface whose photons this texel receives
  std::vector<float> region_area;  // valid texels: area of the texel and of those merged into it
  std::vector<int32_t> owner;      // chart of the texel (-1: none)
  std::vector<uint32_t> target;    // the texel whose estimate this one uses
  std::vector<uint8_t> state;      // texel_state
  std::vector<Color> value[4];     // irradiance W/m^2 by side * 2 + layer (side 0: front, 1: back)
  size_t index(int x, int y) const { return size_t(y) * size_t(width) + size_t(x); }
};

struct BakeStats {
  uint64_t photons = 0;  // photons baked
  uint64_t dropped = 0;  // photons that found no texel of their chart (should be 0)
  double seconds = 0;
};

class Lightmaps {
 public:
  Lightmaps() = default;
  /// The atlases and every texel's area, chart and state (before any photon is traced).
  /// Throws std::invalid_argument for invalid options.
  Lightmaps(const SceneData& scene, const LightmapOptions& options);

  /// Adds every photon (its power already divided by the emitted count) to its texel, then
  /// turns power into irradiance and dilates. `hits` is parallel to `photons`. Replaces any
  /// earlier bake.
  BakeStats bake(std::span<const Photon> photons, std::span<const PhotonHit> hits);

  /// Sets the texels from another solver than photon baking (radiosity): values[m][side * 2 +
  /// layer] holds an irradiance (W/m^2) for every texel of mesh m's grid; the texels a chart
  /// covers (valid or merged) keep their own value and the empty ones around charts are filled
  /// by dilation, as after bake(). Replaces any earlier bake. Throws std::invalid_argument when
  /// the sizes do not match the grids.
  void set_texels(const std::vector<std::array<std::vector<Color>, 4>>& values);

  /// Bilinearly interpolated irradiance (W/m^2) at barycentrics (b1, b2) of triangle `prim`,
  /// on the side of the surface `toward` points to, from texels of that triangle's chart only.
  Color irradiance(uint32_t prim, float b1, float b2, Vec3 toward, LightmapLayer layer) const;

  const LightmapAtlas& atlas() const { return atlas_; }
  const std::vector<LightmapGrid>& grids() const { return grids_; }
  bool empty() const { return grids_.empty(); }
  uint64_t texels() const { return atlas_.texels(); }
  /// Bytes held per texel (all arrays of all grids, divided by the texel count).
  double bytes_per_texel() const;
  /// One mesh's lightmap as an image: R G B = front full irradiance, then indirect.R/G/B,
  /// back.R/G/B, back_indirect.R/G/B, area (m^2 per texel) and valid (1 valid, 0.5 merged or
  /// dilated, 0 empty).
  Image image(size_t mesh) const;
  /// True when any texel of the mesh received light on its back side.

 private:
  LightmapOptions options_;
  LightmapAtlas atlas_;
  std::vector<LightmapGrid> grids_;
  std::vector<Vec3> tri_ng_;  // unit geometric normals (counter-clockwise), by triangle

  /// The texel of `chart` that receives what lands at texel point p (texel units).
  std::optional<size_t> home(const LightmapGrid& g, int32_t chart, Vec2 p) const;
  void dilate(LightmapGrid& g) const;
};

/// A file-name stem for mesh `mesh`'s lightmap: "lightmap-<mesh>-<name>", the name reduced to
/// letters, digits, '-' and '_'.
std::string lightmap_file_stem(size_t mesh, const std::string& name);

}  // namespace caustic
