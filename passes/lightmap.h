// The lightmap pass (`--method lightmap`) and lightmap final-gather lookups
// (`--gather-source lightmap`): the pieces passes/pm.cpp calls. The eye path is pm-direct's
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

/// The lightmaps' options from the photon-mapping options.
LightmapOptions lightmap_options(const PhotonMappingOptions& po);

/// Builds the atlases and texel areas (before shooting); adds lightmaps.* figures to stats.
Lightmaps prepare_lightmaps(const SceneData& scene, const PhotonMappingOptions& po, Stats& stats,
                            bool quiet);

/// Bakes the global map's photons (with hit records) into `maps`; adds figures to stats.
void bake_lightmaps(Lightmaps& maps, const PhotonSet& global, Stats& stats);

/// Indirect radiance toward wo at a Lambertian first hit: albedo / pi x the lightmap's
/// indirect irradiance on wo's side. nullopt for other materials (the caller falls back to a
/// photon estimate).
std::optional<Color> lightmap_indirect(const Lightmaps& maps, const SurfaceHit& hit,
                                       const Shading& sh, Vec3 wo);

/// Reflected radiance at a gather ray's Lambertian end y toward wo: albedo / pi x the full
/// irradiance (direct included, as radiance photons give). nullopt for other materials.
std::optional<Color> lightmap_gather(const Lightmaps& maps, const SurfaceHit& hit,
                                     const Shading& sh, Vec3 wo);

}  // namespace caustic
