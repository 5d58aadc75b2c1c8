// The radiosity pass (`--method radiosity`, `caustic bake --solver radiosity`, `caustic maps
// --solver radiosity`): the lightmap atlas of the diffuse surfaces, solved by radiosity
// (radiosity/radiosity.h), with its figures in the stats; the per-sample estimator is
// radiosity_li (passes/estimators.h). See docs/radiosity.md.
#pragma once

#include "core/scene.h"
#include "core/stats.h"
#include "lightmaps/lightmap.h"
#include "passes/options.h"

namespace caustic {

struct RadiosityLightmaps {
  Lightmaps maps;
  radiosity::RadiosityReport report;
};

/// Builds the atlas of `options.lightmap` and fills it with the radiosity solution; progress
/// on stderr unless quiet; radiosity.* figures and pass times in stats. Throws
/// std::invalid_argument for invalid options or a scene without a diffuse surface.
RadiosityLightmaps radiosity_lightmaps(const Scene& scene, const RadiosityOptions& options,
                                       Stats& stats, bool quiet);

/// Every solve's iterations as JSON: [{pass, links, iterations: [{iteration, residual,
/// unshot_W, seconds}]}], as the stats and `caustic maps`' maps.json report them.
nlohmann::json radiosity_history_json(const radiosity::RadiosityReport& r);

}  // namespace caustic
