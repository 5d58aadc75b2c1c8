// The lightmap pass (`--method lightmap`) and lightmap final-gather lookups
// (`--gather-source lightmap`): the pieces passes/pm.cpp, `caustic maps` and `caustic bake`
// call. The eye path is pm-direct's
// (emission, next-event estimation, ideal specular chains, the caustic map at the first
// non-specular hit); the indirect diffuse term is read from the lightmaps' indirect layer.
// See docs/lightmaps.md.
#pragma once

#include <optional>

#include "core/scene.h"
#include "core/stats.h"
#include "lightmaps/lightmap.h"
#include "passes/pass.h"
#include "passes/shading.h"

namespace caustic {

/// Whether the options and method bake lightmaps in the shooting pass.
bool wants_lightmaps(Method method, const PhotonMappingOptions& po);

/// Builds the atlases and texel areas (before shooting); adds lightmaps.* figures to stats and
/// prints the atlases' notes unless quiet. Shared by the passes, `caustic maps` and `bake`.
Lightmaps prepare_lightmaps(const SceneData& scene, const LightmapOptions& options, Stats& stats,
                            bool quiet);

/// Bakes the global map's photons (with hit records) into `maps`; adds figures to stats.
BakeStats bake_lightmaps(Lightmaps& maps, const PhotonSet& global, Stats& stats);

/// Reflected radiance toward wo at a Lambertian hit: albedo / pi x the lightmap's irradiance
/// on wo's side, from `layer`: Indirect at the lightmap method's first hits (next-event
/// estimation and the caustic map have the rest), Full at final-gather ends (everything, as
/// radiance photons give). nullopt for other materials (the caller falls back to photons).
std::optional<Color> lightmap_radiance(const Lightmaps& maps, const SurfaceHit& hit,
                                       const Shading& sh, Vec3 wo, LightmapLayer layer);

}  // namespace caustic
