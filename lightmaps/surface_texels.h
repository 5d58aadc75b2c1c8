// What the surface under each lightmap texel looks like: the albedo (base colour x texture at
// the point's TEXCOORD_0) and the emitted radiance of the triangle of the texel's own chart
// nearest to the texel's centre. `caustic bake --bake-mode unlit` multiplies it with the baked
// irradiance into the lit texture that any glTF viewer shows.
#pragma once

#include <vector>

#include "core/scene_data.h"
#include "lightmaps/lightmap.h"

namespace caustic {

struct SurfaceTexels {
  std::vector<Color> albedo;    // per texel of the mesh's grid (0 where no chart reaches)
  std::vector<Color> emission;  // W m^-2 sr^-1, front side
};

/// The surface under every texel of mesh `mesh`'s grid. Throws std::out_of_range for a mesh
/// the lightmaps do not have.
SurfaceTexels surface_texels(const Lightmaps& maps, const SceneData& scene, size_t mesh);

/// The lit radiance leaving the front of every texel of mesh `mesh`, W m^-2 sr^-1: emission +
/// albedo x full irradiance / pi (a Lambertian surface), as an R G B image.
Image lit_texels(const Lightmaps& maps, const SceneData& scene, size_t mesh);

}  // namespace caustic
