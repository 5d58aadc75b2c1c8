// The render passes' shared entry point: options in, a film and stats out.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/camera.h"
#include "core/film.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "core/stats.h"
#include "photon/density.h"

namespace caustic {

enum class Method { Raycast, Whitted, Path, Light, Pm, PmDirect };
Method parse_method(std::string_view name);  // throws std::invalid_argument
std::string_view method_name(Method m);

/// Photon mapping (`pm`, `pm-direct`; see docs/pm.md). Zero counts and radii mean "from the
/// scene"; validate() throws std::invalid_argument for values out of range.
struct PhotonMappingOptions {
  uint64_t global_photons = 200000;   // stored photons in the global map
  uint64_t caustic_photons = 100000;  // stored photons in the caustic map
  uint64_t shadow_photons = 100000;   // stored photons in the shadow map (used when shadow_map)
  uint32_t k = 100;                   // photons per global-map estimate (radiance photons, glossy hits)
  uint32_t caustic_k = 50;            // photons per caustic estimate
  uint32_t shadow_k = 16;             // shadow-map photons consulted per light sample
  float max_radius = 0;               // search radius limit, metres; 0 = 5% of the scene's diagonal
  Filter filter = Filter::Cone;       // density-estimation filter (caustic and global estimates)
  float flatten = 1.0f;               // EstimateOptions::flatten (1: spherical search, no curvature bias)
  float radiance_photon_fraction = 0.25f;  // share of global photons that become radiance photons
  uint32_t gather_theta = 4, gather_phi = 16;  // final gather strata: M (theta) x N (phi) rays
  bool irradiance_cache = true;
  float cache_accuracy = 0.25f;       // Ward's a: a record is used within a x its radius
  float cache_min_pixels = 4.0f;      // record radius clamp, pixel footprints at the record
  float cache_max_pixels = 40.0f;
  int cache_coarsest_stride = 16;     // overture grids: pixel strides coarsest, /2, ..., finest
  int cache_finest_stride = 1;
  bool shadow_map = false;            // Jensen's shadow photons decide visibility where they agree
  /// GGX surfaces with roughness below this are followed like ideal specular ones (one BSDF
  /// sample, next-event estimation with MIS); rougher ones are gathered (BSDF-sampled, uncached).
  float glossy_roughness = 0.2f;
  void validate() const;
};

struct RenderOptions {
  Method method = Method::Path;
  uint32_t spp = 16;           // samples per pixel (light: light paths per pixel)
  double time_budget = 0;      // seconds; > 0 renders progressively until spent
  int max_depth = 1024;        // maximum scattering events per path; Russian roulette ends paths
  int rr_depth = 3;            // bounces before Russian roulette starts
  SamplerKind sampler = SamplerKind::Sobol;
  uint64_t seed = 0;
  FilmLayers layers;
  bool quiet = false;          // no progress bar
  PhotonMappingOptions pm;     // pm and pm-direct only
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
RenderResult render(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& options);

}  // namespace caustic
