#include "passes/plan.h"

#include <cstdio>
#include <optional>
#include <stdexcept>

namespace caustic {

MethodNeeds method_needs(const RenderOptions& options) {
  const MethodInfo& info = method_info(options.method);
  MethodNeeds needs;
  needs.method = std::string(info.name);
  needs.photon_maps = info.photon_maps;
  needs.irradiance_cache = info.irradiance_cache;
  needs.lightmaps = reads_lightmaps(options.method, options.pm.gather_source);
  return needs;
}

AnalysisOptions analysis_options(const RenderOptions& options) {
  AnalysisOptions ao;
  ao.glossy_roughness = options.pm.glossy_roughness;
  ao.max_depth = options.max_depth;
  ao.seed = options.seed;
  ao.shadow_map_photons = options.pm.shadow_photons;
  ao.shadow_k = options.pm.shadow_k;
  ao.max_radius = options.pm.max_radius;
  return ao;
}

Decisions plan_maps(const Scene& scene, const PerspectiveCamera& camera, RenderOptions& options,
                    const MapModes& modes, Stats& stats) {
  const MethodNeeds needs = method_needs(options);
  if (needs.lightmaps && modes.lightmaps == Mode::Off)
    throw std::invalid_argument("lightmaps off, but method " + needs.method + " reads them");
  std::optional<SceneAnalysis> analysis;
  if (needs.photon_maps) {
    analysis = analyse_scene(scene, camera, analysis_options(options));
    add_analysis_stats(stats, *analysis);
  }
  Decisions d = decide(analysis, modes, needs);
  // A map asked for with no photons is a usage error; with auto, no photons means no map.
  auto no_photons = [&](Decision& x, Mode mode, uint64_t photons, const char* flag) {
    if (!needs.photon_maps || photons > 0) return;
    if (mode == Mode::On)
      throw std::invalid_argument(x.name + " on, but " + flag + " 0 stores no photons in it");
    x.run = false;
    x.reason = std::string(flag) + " 0";
  };
  no_photons(d.global_map, modes.global_map, options.pm.global_photons, "--photons");
  no_photons(d.caustic_map, modes.caustic_map, options.pm.caustic_photons, "--caustic-photons");
  if (!d.global_map.run && d.irradiance_cache.run) {
    d.irradiance_cache.run = false;
    d.irradiance_cache.reason = "no global map to gather from";
  }
  if (needs.photon_maps) {
    PhotonMappingOptions& po = options.pm;
    po.caustic_map = d.caustic_map.run;
    po.global_map = d.global_map.run;
    po.shadow_map = d.shadow_map.run;
    po.irradiance_cache = d.irradiance_cache.run;
    po.specular_recursion = d.specular_recursion.run;
    po.lightmaps = d.lightmaps.run;
    if (!options.quiet)
      for (const Decision* x : d.all()) std::fprintf(stderr, "caustic: %s\n", x->line().c_str());
  }
  add_decision_stats(stats, d);
  return d;
}

}  // namespace caustic
