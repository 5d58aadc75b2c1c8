// From `auto|on|off` to the maps and passes a render runs: the scene analysis
// (passes/analysis.h) when the method uses photon maps, its decisions written into the
// render options. `caustic render`, `caustic study` and the tests all plan through here.
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "core/stats.h"
#include "passes/analysis.h"
#include "passes/pass.h"

namespace caustic {

/// What options.method can use: photon maps, the irradiance cache, lightmaps.
MethodNeeds method_needs(const RenderOptions& options);
/// The analysis settings that follow the render's (near-specular roughness, depth, seed, the
/// shadow map's size and k, the search radius).
AnalysisOptions analysis_options(const RenderOptions& options);

/// Runs the analysis when options.method uses photon maps, decides every map and pass from
/// `modes`, writes the decisions into options.pm, prints one line per decision on stderr
/// unless options.quiet, and adds the analysis and the decisions to `stats`.
Decisions plan_maps(const Scene& scene, const PerspectiveCamera& camera, RenderOptions& options,
                    const MapModes& modes, Stats& stats);

}  // namespace caustic
