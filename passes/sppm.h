// Stochastic progressive photon mapping (`sppm`, Hachisuka and Jensen 2009). Each pass traces
// `spp` camera samples per pixel through ideal (and near-ideal) specular chains to their first
// non-specular vertex, the visible point, where next-event estimation gives direct light; then
// shoots fresh photons with the shooting pass itself (photon/shoot.h, global map, seeds from
// the pass index) and folds those within each pixel's radius into the pixel's statistics
// (N, tau, R; photon/progressive.h). docs/pm.md, "sppm".
#pragma once

#include <cstdint>

#include "core/camera.h"
#include "core/film.h"
#include "core/scene.h"
#include "core/stats.h"
#include "passes/pass.h"

namespace caustic {

/// Photon passes without --passes or --time: one pass of sppm is a single photon map's
/// density estimate with radii set from the first pass (docs/pm.md); eight let the per-pixel
/// radii shrink and average eight maps' noise (measured on scenes/hard/fov-1e-4).
inline constexpr uint32_t kSppmDefaultPasses = 8;

struct SppmResult {
  uint64_t passes = 0;             // photon passes run
  uint64_t samples_per_pixel = 0;  // visible points per pixel, over all passes
  RayCounts rays;
  uint64_t nonfinite = 0;  // samples or pixels dropped for a non-finite value
};

/// Runs options.passes passes (0: kSppmDefaultPasses; with a time budget, as many as fit, at
/// least one, at most options.passes when set) and adds
/// each pixel's estimate to `film` once. Deterministic per seed at any thread count: every
/// pixel's statistics are updated from its own visible points and an exact radius query on
/// the pass's photons. Memory does not grow with the pass count. Adds its figures to stats.
SppmResult render_sppm(const Scene& scene, const PerspectiveCamera& camera,
                       const RenderOptions& options, Film& film, Stats& stats);

}  // namespace caustic
