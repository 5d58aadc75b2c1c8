// Jensen's two-pass photon mapping (`pm`) and its first-hit variant (`pm-direct`): the maps,
// radiance photons and irradiance cache built before the image pass, and the per-sample
// estimator the tile driver calls. The estimator, its Heckbert decomposition and every rule
// are in docs/pm.md.
#pragma once

#include <cstdint>
#include <memory>

#include "core/camera.h"
#include "core/film.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "core/stats.h"
#include "passes/pass.h"

namespace caustic {

/// What one sample contributed, by component (they add up to the returned radiance), and
/// how its indirect light at a Lambertian first hit was obtained.
struct PmSample {
  Color direct;    // emission seen directly + next-event estimation at the first hit
  Color specular;  // everything seen through at least one ideal (or near-ideal) specular bounce
  Color caustic;   // caustic-map estimate at the first non-specular hit
  Color indirect;  // final gather (pm) or global-map estimate (pm-direct) there
  uint32_t interpolated = 0;  // indirect light interpolated from the irradiance cache
  uint32_t computed = 0;      // ... or final-gathered for this sample (no record covered it)
};

/// Counters the driver sums over all samples.
struct PmCounters {
  uint64_t interpolated = 0, computed = 0;
};

class PhotonMapping {
 public:
  /// Shoots the photon maps, builds their kD-trees and the radiance photons (pm), and runs
  /// the irradiance-cache overture (pm with the cache on), each with a progress bar unless
  /// options.quiet. Adds the figures of each stage to `stats`; counts cache records in
  /// `film` (its cache layer) when given. Throws std::invalid_argument for invalid options.
  ///
  /// `pass` > 0 makes it photon pass `pass` (1-based) of progressive photon mapping: the
  /// caller gives the pass's seed in options.seed (progressive_pass_seed), and every
  /// estimate's k and search radius limit shrink by progressive_radius2_scale(pass,
  /// options.alpha) (docs/pm.md, "Progressive pm"). Pass 1 is the one-pass estimator.
  PhotonMapping(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& options,
                Stats& stats, Film* film, uint64_t pass = 0);
  ~PhotonMapping();
  PhotonMapping(const PhotonMapping&) = delete;
  PhotonMapping& operator=(const PhotonMapping&) = delete;

  /// Radiance along a camera ray whose closest hit is `hit`; `out` receives the components.
  /// Thread-safe.
  Color li(Ray ray, const std::optional<SurfaceHit>& hit, Sampler& sampler, RayCounts& rays,
           SampleId id, PmSample& out) const;

  /// Adds the image pass's figures (gather rays, skipped shadow rays, cache use) to stats.
  void add_image_stats(Stats& stats, const RayCounts& rays, const PmCounters& counters) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace caustic
