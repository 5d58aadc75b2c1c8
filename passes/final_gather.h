// Final gathering (Jensen 1996): the indirect light at a non-specular point, from rays that
// follow ideal specular chains to a non-specular surface where the global photon map (its
// radiance photons, or the lightmaps) gives the reflected radiance. Used by pm's eye paths
// and by the irradiance cache's overture. See docs/pm.md.
#pragma once

#include <optional>

#include "core/rng.h"
#include "core/scene.h"
#include "lightmaps/lightmap.h"
#include "passes/irradiance_cache.h"
#include "passes/pass.h"
#include "passes/shading.h"
#include "photon/density.h"
#include "photon/photon_map.h"

namespace caustic {

/// What the shooting pass leaves for gathering: the three maps, the radiance photons built
/// from the global map, the lightmaps (when baked), and how each map is estimated.
struct PhotonMaps {
  PhotonMap global, caustic, shadow;
  RadiancePhotons radiance;
  std::optional<Lightmaps> lightmaps;
  EstimateOptions global_est, caustic_est, radiance_est;
  float max_radius = 0;  // metres
};

/// Per-thread query buffers of the photon-mapping passes (no allocation once warm).
PhotonQuery& thread_query();

/// Whether the photon (or radiance photon) at `p`, stored on a surface facing `n` (turned to
/// the side its light arrived from), is visible from the surface point `x` (whose normal on
/// the side it is seen from is `nx`): one shadow ray between the two ends, each lifted off its
/// surface. Photon
/// maps are searched in 3D, so a wall thinner than the search radius lets light through
/// ("light leaks"); this is the test that stops it (docs/pm.md, "Leaks").
bool photon_visible(const Scene& scene, const SurfaceHit& x, Vec3 nx, Vec3 p, Vec3 n,
                    RayCounts& rays);

/// radiance_estimate (photon/density.h) at a surface point, or zero when the map's nearest
/// photon to it is not visible from it (photon_visible): the estimate would be light leaking
/// through a wall.
Color visible_estimate(const Scene& scene, const PhotonMap& map, const SurfaceHit& hit,
                       const Shading& sh, Vec3 wo, const EstimateOptions& est, RayCounts& rays);

class FinalGather {
 public:
  /// `maps` must outlive the gatherer; max_depth and rr_depth bound the specular chains.
  FinalGather(const Scene& scene, const PhotonMaps& maps, const PhotonMappingOptions& po,
              int max_depth, int rr_depth)
      : scene_(scene), maps_(maps), po_(po), max_depth_(max_depth), rr_depth_(rr_depth) {}

  /// Outgoing reflected radiance at a gather ray's non-specular end y toward wo, from the
  /// global map (direct photons included: at y the map must give everything). Lambertian:
  /// albedo / pi x the covering radiance photon's irradiance (or the lightmap's); glossy: a
  /// radiance estimate.
  Color global_radiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo, RayCounts& rays) const;

  struct Hit {
    Color radiance;
    float distance = kInf;  // to the first surface hit (kInf: the ray left the scene)
  };
  /// A gather ray from `from` along wi: through ideal specular surfaces (sampling the delta
  /// BSDF, Russian roulette after rr_depth bounces) to a non-specular surface y, where the
  /// global map gives the radiance. Emission and the background are not counted: light
  /// reaching the point straight from an emitter is next-event estimation's, and through
  /// ideal specular surfaces only the caustic map's.
  Hit trace(const SurfaceHit& from, Vec3 wi, Pcg32& rng, RayCounts& rays) const;

  /// Cosine-stratified M x N gather at a Lambertian point: per-stratum radiance and distance.
  HemisphereGather hemisphere(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                              RayCounts& rays) const;
  /// Indirect irradiance E at a Lambertian point by a brute-force (uncached) final gather.
  Color irradiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                   RayCounts& rays) const;
  /// Indirect radiance at a rough glossy point: a final gather by BSDF sampling (M x N
  /// strata of the BSDF's 2D sample), not cached.
  Color glossy(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
               RayCounts& rays) const;

 private:
  const Scene& scene_;
  const PhotonMaps& maps_;
  const PhotonMappingOptions& po_;
  int max_depth_, rr_depth_;
};

}  // namespace caustic
