// Render options, in one place: the methods and their names, every options struct with its
// defaults written once, one validate() per struct, and the rules that follow from a method
// (which maps it uses, the default search radius). `caustic render | maps | bake | inspect |
// study`, the help texts and the README's flag tables all read their defaults from here.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "core/film.h"
#include "core/math.h"
#include "core/roulette.h"
#include "core/sampler.h"
#include "lightmaps/lightmap.h"
#include "passes/irradiance_cache.h"
#include "photon/density.h"
#include "photon/map_file.h"
#include "photon/progressive.h"
#include "photon/shoot.h"
#include "radiosity/radiosity.h"

namespace caustic {

enum class Method {
  Raycast,
  Whitted,
  Path,
  Light,
  Pm,
  PmDirect,
  Lightmap,
  Sppm,
  Radiosity,
  Bdpt,
  Vcm,
  Mlt,
  Distribution
};

/// What each method is and what it can use.
struct MethodInfo {
  Method method;
  std::string_view name;     // "pm-direct"
  std::string_view summary;  // one line, in Heckbert's notation where it helps
  bool photon_maps;          // shoots caustic / global / shadow maps (and runs the analysis)
  bool irradiance_cache;     // final gathering with Ward's cache
  /// Solves the whole equation L (S|D)* E, every path class the camera can see (raycast and
  /// whitted do not by design; the light tracer misses L ... S E).
  bool complete;
  /// Unbiased for a fixed sample count (its error is all variance, which its per-pixel
  /// variance shows); the others are consistent at best.
  bool unbiased;
};
/// Every method, in the order help texts list them.
std::span<const MethodInfo> methods();
const MethodInfo& method_info(Method m);
Method parse_method(std::string_view name);  // throws std::invalid_argument
std::string_view method_name(Method m);
/// "raycast, whitted, ... or lightmap" / "raycast | whitted | ...".
std::string method_list(std::string_view separator, std::string_view last_separator);
bool uses_photon_maps(Method m);
/// Whether a method renders in photon passes (--passes, --alpha; under --time until the
/// budget is spent): pm and pm-direct (progressive photon mapping, docs/pm.md) and sppm.
bool renders_in_passes(Method m);

/// How `path` samples direct light at non-ideal vertices: light sampling and BSDF sampling
/// combined by the power heuristic (Mis), light sampling only (Light: emitters reached by a
/// BSDF-sampled ray are not counted there), or BSDF sampling only (Bsdf: no shadow rays;
/// point, spot and directional lights are then never reached). All three are unbiased for
/// area lights and the environment.
enum class Strategy { Mis, Light, Bsdf };
Strategy parse_strategy(std::string_view name);  // throws std::invalid_argument
std::string_view strategy_name(Strategy s);

/// Where `pm`'s final gather reads the light at a gather ray's Lambertian end: radiance
/// photons (Photons), or the lightmaps' full irradiance there (Lightmap; docs/lightmaps.md).
enum class GatherSource : uint8_t { Photons, Lightmap };
GatherSource parse_gather_source(std::string_view name);  // throws std::invalid_argument
std::string_view gather_source_name(GatherSource s);

/// Whether a render reads lightmaps: method lightmap, or pm gathering from them.
inline bool reads_lightmaps(Method m, GatherSource source) {
  return m == Method::Lightmap || (m == Method::Pm && source == GatherSource::Lightmap);
}

/// "40000", "40k", "1.5M", "2G" as a whole number in [lo, hi]. Throws std::invalid_argument
/// (without a flag name: the caller adds it).
uint64_t parse_count(std::string_view text, uint64_t lo, uint64_t hi);

/// Final-gather rays "N" or "MxN" (theta x phi strata, M x N <= 65536) as (M, N); for a
/// plain N, M is the divisor of N nearest sqrt(N / pi) (Ward's rule N = pi M), so that
/// M x N = N exactly. Throws std::invalid_argument.
std::pair<uint32_t, uint32_t> parse_gather_rays(std::string_view text);

/// The photon search radius limit when none is given: 5 % of the scene's bounding-box
/// diagonal, or 5 cm for an empty or degenerate scene (never NaN, never 0).
float default_search_radius(const Bounds& bounds);
inline constexpr float kDefaultSearchRadiusFraction = 0.05f;

/// Largest image side accepted, in pixels.
inline constexpr int kMaxImageSide = 16384;
/// Largest photon target of any map (photon/shoot.h).
inline constexpr uint64_t kMaxPhotons = kMaxPhotonTarget;

/// Lightmaps as rendering reads them: LightmapOptions with a 1-texel box filter.
inline LightmapOptions default_render_lightmap() {
  LightmapOptions o;
  o.filter_radius = 1;
  return o;
}

/// Radiosity (`radiosity`; docs/radiosity.md): its solver, stopping rules, links, and the
/// atlas of its patches (the lightmap texels).
using RadiosityOptions = radiosity::RadiosityOptions;

/// Photon mapping (`pm`, `pm-direct`, `lightmap`; see docs/pm.md). A zero max_radius means
/// "from the scene" (default_search_radius).
struct PhotonMappingOptions {
  uint64_t global_photons = 200000;   // stored photons in the global map
  uint64_t caustic_photons = 100000;  // stored photons in the caustic map
  uint64_t shadow_photons = 100000;   // stored photons in the shadow map (used when shadow_map)
  uint32_t k = 100;              // photons per global-map estimate (radiance photons, glossy hits)
  uint32_t caustic_k = 50;       // photons per caustic estimate
  uint32_t shadow_k = 16;        // shadow-map photons consulted per light sample
  float max_radius = 0;          // search radius limit, metres; 0 = default_search_radius
  Filter filter = Filter::Cone;  // density-estimation filter (caustic and global estimates)
  float flatten = 1.0f;  // EstimateOptions::flatten (1: spherical search, no curvature bias)
  float radiance_photon_fraction = 0.25f;  // share of global photons that become radiance photons
  uint32_t gather_theta = 4, gather_phi = 16;  // final gather strata: M (theta) x N (phi) rays
  bool irradiance_cache = true;
  CacheOptions cache;       // Ward's cache: accuracy, record radius clamps, overture strides
  bool shadow_map = false;  // Jensen's shadow photons decide visibility where they agree
  /// Lightmaps (docs/lightmaps.md): bake them in the shooting pass. Method lightmap and gather
  /// source lightmap bake them whatever this says.
  bool lightmaps = false;
  GatherSource gather_source = GatherSource::Photons;
  LightmapOptions lightmap = default_render_lightmap();  // atlas density or budget, filter
  /// Which maps and passes run; the app sets them from `auto|on|off` and the scene analysis
  /// (passes/analysis.h). No caustic map: caustic_photons are not shot. No global map: no
  /// global photons, radiance photons, final gathering or irradiance cache; the indirect
  /// term is zero (the analysis turns it off only where no L D D path can reach the eye).
  bool caustic_map = true;
  bool global_map = true;
  /// Eye paths continue through S (and near-S glossy) surfaces; off only where the analysis
  /// saw no such surface from the camera (an S hit then ends the eye path).
  bool specular_recursion = true;
  /// GGX surfaces with roughness below this are followed like ideal specular ones (one BSDF
  /// sample, next-event estimation with MIS); rougher ones are gathered (BSDF-sampled,
  /// uncached).
  float glossy_roughness = 0.2f;
  /// Photons shot earlier (`--load-maps`, photon/map_file.h), used instead of shooting; the
  /// caller has checked that they fit (scene, seed, sampler, depth, the maps this render uses).
  std::shared_ptr<const MapFile> loaded_maps;
  void validate() const;  // throws std::invalid_argument naming the field
};

/// `bdpt` (docs/bidirectional.md). Strategy images: the render also keeps, for every (s, t)
/// with s + t - 2 <= strategy_depth scattering events, that strategy's contributions with and
/// without their MIS weights (RenderResult::strategies).
struct BdptOptions {
  bool strategy_images = false;
  int strategy_depth = 4;  // deepest paths shown, 0..8 (0: the emitters seen directly)
  void validate() const;   // throws std::invalid_argument naming the field
};

/// vcm's sub-methods (SmallVCM's): vcm = connection and merging; bpt = connection only (bdpt's
/// estimator); ppm = merging at the first non-specular camera vertex only, without MIS
/// (progressive photon mapping); bpm = merging at every camera vertex, MIS among the merges.
enum class VcmMode { Vcm, Bpt, Ppm, Bpm };
VcmMode parse_vcm_mode(std::string_view name);  // throws std::invalid_argument
std::string_view vcm_mode_name(VcmMode m);

/// `vcm`: vertex connection and merging (Georgiev et al. 2012). Iteration i (1-based) merges
/// within r_i, r_i^2 = r_1^2 progressive_radius2_scale(i, RenderOptions::alpha)
/// (photon/progressive.h, the progressive photon mappers' rule).
struct VcmOptions {
  VcmMode mode = VcmMode::Vcm;
  float radius = 0;       // r_1 in metres; 0 = kVcmRadiusFraction of the scene diagonal
  void validate() const;  // throws std::invalid_argument naming the field
};
inline constexpr float kVcmRadiusFraction = 0.005f;

/// `mlt`: primary-sample-space Metropolis light transport (Kelemen et al. 2002) over bdpt's
/// path sampler. RenderOptions::spp counts mutations per pixel.
inline constexpr uint32_t kMltBootstrap = 100000;  // pbrt's bootstrap (mlt_bootstrap_samples)
struct MltOptions {
  float large_step_probability = 0.3f;  // in [0, 1]
  float mutation_sigma = 0.01f;         // small steps: Gaussian of this deviation, in (0, 1)
  uint32_t chains = 1000;               // independent Markov chains, 1..2^24
  uint32_t bootstrap = 0;  // bootstrap samples estimating b, 1..2^28; 0: mlt_bootstrap_samples
  void validate() const;   // throws std::invalid_argument naming the field
};

/// `distribution`: Cook's distribution ray tracing, `branching` BSDF-sampled children at every
/// non-ideal vertex, to a fixed depth: RenderOptions::max_depth, or `max_depth` when that says
/// "no limit" (kMaxPathDepth: the method has none). A render whose estimated ray count exceeds
/// kDistributionForceRays needs `force`.
struct DistributionOptions {
  uint32_t branching = 4;  // 1..1024
  int max_depth = 4;       // the method's default depth (its cost grows as branching^depth)
  bool force = false;
  void validate() const;  // throws std::invalid_argument naming the field
};
inline constexpr double kDistributionForceRays = 1e11;  // about 3 hours at 10 M rays/s

/// A pixel window [x0, x1) x [y0, y1) of the frame; an empty one (the default) is the whole
/// frame.
struct PixelWindow {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool operator==(const PixelWindow&) const = default;
};

struct RenderOptions {
  Method method = Method::Pm;
  uint32_t spp = 16;       // samples per pixel (light: light paths per pixel)
  double time_budget = 0;  // seconds; > 0 renders progressively until spent
  /// Photon passes (renders_in_passes methods): each shoots fresh photons (seeds from the
  /// pass index) and renders `spp` samples per pixel (sppm: visible points) with radii shrunk
  /// by photon/progressive.h; the image is their running mean. 0 (the default): one pass, or
  /// under a time budget as many as fit. 1 = one-pass pm. Under a time budget a nonzero value
  /// caps the passes; pm and pm-direct then spend the rest on eye samples with the last
  /// pass's maps (passes = 1: one-pass pm under --time), sppm stops.
  uint32_t passes = 0;
  /// pm and pm-direct under a time budget with passes 0 (as many passes as fit): the per-pass
  /// sizes the caller left at their defaults, which passes/pass_size.h then chooses for the
  /// budget (caustic render and study: those whose flag or parameter was not given). false:
  /// as set.
  struct BudgetSized {
    bool global_photons = false, caustic_photons = false, spp = false;
  } budget_sized;
  double alpha = kDefaultAlpha;   // the progressive rule's alpha, in (0, 1]
  int max_depth = kMaxPathDepth;  // most scattering events per path (default: no limit but
                                  // the safety stop; Russian roulette ends paths)
  int rr_depth = 3;               // bounces before Russian roulette starts
  /// `path` only (pm keeps Russian roulette): RussianRoulette is unbiased; Fractional ends a
  /// path, from rr_depth on, once its throughput's largest channel falls below
  /// fractional_threshold, losing the rest of its energy (biased, for the study suite).
  Termination termination = Termination::RussianRoulette;
  float fractional_threshold = 0.01f;  // in (0, 1)
  Strategy strategy = Strategy::Mis;   // `path` only: direct-light sampling strategy
  SamplerKind sampler = SamplerKind::Sobol;
  uint64_t seed = 0;
  FilmLayers layers;
  bool quiet = false;          // no progress bar
  PhotonMappingOptions pm;     // photon-mapping methods only
  RadiosityOptions radiosity;  // radiosity only
  /// A part of a split render (docs/farm.md): only the pixels of `crop` (empty: all), and
  /// only samples [sample_begin, sample_end) of each (0, 0: all spp), or for progressive pm
  /// (pm, pm-direct with passes > 1) only photon passes [pass_begin, pass_end) (0-based; 0, 0:
  /// all passes). spp and passes stay the whole render's, so each sample and pass is seeded
  /// (and its radii set) as in the whole render.
  PixelWindow crop;
  uint64_t sample_begin = 0, sample_end = 0;
  uint64_t pass_begin = 0, pass_end = 0;
  bool partial() const { return !crop.empty() || sample_end > 0 || pass_end > 0; }
  BdptOptions bdpt;
  VcmOptions vcm;
  MltOptions mlt;
  DistributionOptions distribution;
  void validate() const;  // throws std::invalid_argument naming the field

 private:
  void validate_solver_options() const;  // bdpt, vcm, mlt, distribution
};

/// The bootstrap mlt runs: MltOptions::bootstrap, or when that is 0 kMltBootstrap, but no more
/// than the render's mutations (spp x pixels; with a time budget 4 per pixel) and no fewer
/// than its chains: a bootstrap far larger than the render it normalises costs more than the
/// render (16 x 16 pixels at 8 mutations per pixel are 2048 mutations).
uint32_t mlt_bootstrap_samples(const RenderOptions& options, uint64_t pixels);

}  // namespace caustic
