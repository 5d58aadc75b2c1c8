// The render passes' shared entry point: options in, a film and stats out.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "core/camera.h"
#include "core/film.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "core/stats.h"
#include "lightmaps/lightmap.h"
#include "photon/density.h"
#include "photon/shoot.h"

namespace caustic {

enum class Method { Raycast, Whitted, Path, Light, Pm, PmDirect, Lightmap };
Method parse_method(std::string_view name);  // throws std::invalid_argument
std::string_view method_name(Method m);

/// How `path` samples direct light at non-ideal vertices: light sampling and BSDF sampling
/// combined by the power heuristic (Mis), light sampling only (Light: emitters reached by a
/// BSDF-sampled ray are not counted there), or BSDF sampling only (Bsdf: no shadow rays;
/// point, spot and directional lights are then never reached). All three are unbiased for
/// area lights and the environment.
enum class Strategy { Mis, Light, Bsdf };
Strategy parse_strategy(std::string_view name);  // throws std::invalid_argument
std::string_view strategy_name(Strategy s);
Termination parse_termination(
    std::string_view name);  // "rr" | "fractional"; throws std::invalid_argument
std::string_view termination_name(Termination t);

/// Where `pm`'s final gather reads the light at a gather ray's Lambertian end: radiance
/// photons (Photons), or the lightmaps' full irradiance there (Lightmap; docs/lightmaps.md).
enum class GatherSource : uint8_t { Photons, Lightmap };
GatherSource parse_gather_source(
    std::string_view name);  // "photons" | "lightmap"; throws std::invalid_argument
std::string_view gather_source_name(GatherSource s);

/// Lightmaps as rendering reads them: LightmapOptions with a 1-texel box filter.
inline LightmapOptions default_render_lightmap() {
  LightmapOptions o;
  o.filter_radius = 1;
  return o;
}

/// Photon mapping (`pm`, `pm-direct`; see docs/pm.md). Zero counts and radii mean "from the
/// scene"; validate() throws std::invalid_argument for values out of range.
struct PhotonMappingOptions {
  uint64_t global_photons = 200000;   // stored photons in the global map
  uint64_t caustic_photons = 100000;  // stored photons in the caustic map
  uint64_t shadow_photons = 100000;   // stored photons in the shadow map (used when shadow_map)
  uint32_t k = 100;              // photons per global-map estimate (radiance photons, glossy hits)
  uint32_t caustic_k = 50;       // photons per caustic estimate
  uint32_t shadow_k = 16;        // shadow-map photons consulted per light sample
  float max_radius = 0;          // search radius limit, metres; 0 = 5% of the scene's diagonal
  Filter filter = Filter::Cone;  // density-estimation filter (caustic and global estimates)
  float flatten = 1.0f;  // EstimateOptions::flatten (1: spherical search, no curvature bias)
  float radiance_photon_fraction = 0.25f;  // share of global photons that become radiance photons
  uint32_t gather_theta = 4, gather_phi = 16;  // final gather strata: M (theta) x N (phi) rays
  bool irradiance_cache = true;
  float cache_accuracy = 0.25f;   // Ward's a: a record is used within a x its radius
  float cache_min_pixels = 4.0f;  // record radius clamp, pixel footprints at the record
  float cache_max_pixels = 40.0f;
  int cache_coarsest_stride = 16;  // overture grids: pixel strides coarsest, /2, ..., finest
  int cache_finest_stride = 1;
  bool shadow_map = false;  // Jensen's shadow photons decide visibility where they agree
  /// Lightmaps (docs/lightmaps.md): bake them in the shooting pass. Method lightmap and gather
  /// source lightmap bake them whatever this says.
  bool lightmaps = false;
  GatherSource gather_source = GatherSource::Photons;
  LightmapOptions lightmap = default_render_lightmap();  // atlas density or budget, filter
  /// Which maps and passes run; the app sets them from `auto|on|off` and the scene analysis
  /// (scenes/analysis.h). No caustic map: caustic_photons are not shot. No global map: no
  /// global photons, radiance photons, final gathering or irradiance cache; the indirect
  /// term is zero (the analysis turns it off only where no L D D path can reach the eye).
  bool caustic_map = true;
  bool global_map = true;
  /// Eye paths continue through S (and near-S glossy) surfaces; off only where the analysis
  /// saw no such surface from the camera (an S hit then ends the eye path).
  bool specular_recursion = true;
  /// GGX surfaces with roughness below this are followed like ideal specular ones (one BSDF
  /// sample, next-event estimation with MIS); rougher ones are gathered (BSDF-sampled, uncached).
  float glossy_roughness = 0.2f;
  void validate() const;
};

/// Final-gather rays "N" or "MxN" (theta x phi strata, M x N <= 65536) as (M, N); for a
/// plain N, M is the divisor of N nearest sqrt(N / pi) (Ward's rule N = pi M), so that
/// M x N = N exactly. Throws std::invalid_argument.
std::pair<uint32_t, uint32_t> parse_gather_rays(std::string_view text);

struct RenderOptions {
  Method method = Method::Path;
  uint32_t spp = 16;       // samples per pixel (light: light paths per pixel)
  double time_budget = 0;  // seconds; > 0 renders progressively until spent
  int max_depth = 1024;    // maximum scattering events per path; Russian roulette ends paths
  int rr_depth = 3;        // bounces before Russian roulette starts
  /// `path` only (pm keeps Russian roulette): RussianRoulette is unbiased; Fractional ends a
  /// path, from rr_depth on, once its throughput's largest channel falls below
  /// fractional_threshold, losing the rest of its energy (biased, for the study suite).
  Termination termination = Termination::RussianRoulette;
  float fractional_threshold = 0.01f;  // in (0, 1)
  Strategy strategy = Strategy::Mis;   // `path` only: direct-light sampling strategy
  SamplerKind sampler = SamplerKind::Sobol;
  uint64_t seed = 0;
  FilmLayers layers;
  bool quiet = false;       // no progress bar
  PhotonMappingOptions pm;  // pm and pm-direct only
};

/// Rays traced, by kind; filled by each pass per tile and summed. `gather` counts final-gather
/// rays (photon mapping; included in total), `shadow_skipped` the shadow rays the shadow map
/// made unnecessary (not traced, not in total).
struct RayCounts {
  uint64_t camera = 0, bounce = 0, shadow = 0, gather = 0, shadow_skipped = 0;
  uint64_t total() const { return camera + bounce + shadow + gather; }
  RayCounts& operator+=(const RayCounts& o) {
    camera += o.camera;
    bounce += o.bounce;
    shadow += o.shadow;
    gather += o.gather;
    shadow_skipped += o.shadow_skipped;
    return *this;
  }
};

struct RenderResult {
  Film film;
  Stats stats;
  uint64_t samples_per_pixel = 0;
  RayCounts rays;
};

/// Renders with the chosen method. Threads come from the caller's TBB arena.
RenderResult render(const Scene& scene, const PerspectiveCamera& camera,
                    const RenderOptions& options);

}  // namespace caustic
