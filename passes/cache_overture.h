// The irradiance cache's overture: before the image pass, Ward's cache is filled over grids
// of decreasing pixel stride (coarsest first), each grid point's first Lambertian hit getting
// a final-gathered record when no record covers it yet. Records of a grid are computed in
// parallel and inserted in grid order, so the cache does not depend on thread count or
// scheduling. See docs/irradiance-cache.md.
#pragma once

#include "core/camera.h"
#include "core/film.h"
#include "core/scene.h"
#include "core/stats.h"
#include "passes/final_gather.h"
#include "passes/irradiance_cache.h"
#include "passes/pass.h"

namespace caustic {

/// The seed of a per-sample (or per-grid-point) generator: seed hashed with a, b and c.
uint64_t sample_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c);

/// Fills `cache` (empty, made with options.pm.cache) for `camera`'s view. Eye paths follow
/// ideal and near-ideal specular surfaces (glossy alpha below `glossy_alpha`) as pm's do.
/// Counts the records in film's cache layer when given; adds pm.cache.* figures to stats.
void run_cache_overture(IrradianceCache& cache, const Scene& scene, const PerspectiveCamera& camera,
                        const FinalGather& gather, const RenderOptions& options, float glossy_alpha,
                        Film* film, Stats& stats);

}  // namespace caustic
