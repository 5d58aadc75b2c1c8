// Scene analysis: which of Heckbert's light path classes L (S|D)* E a scene can produce and
// which the camera sees, from the materials present and a short pilot (a few thousand
// photons and eye rays); and, from that, which maps and passes a render needs. `auto` follows
// the analysis, `on` and `off` always win. The rules are in docs/analysis.md.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/lights.h"
#include "core/material.h"
#include "core/roulette.h"
#include "core/scene.h"
#include "core/stats.h"

namespace caustic {

struct AnalysisOptions {
  uint32_t eye_rays = 4096;         // pilot camera rays (a coarse grid over the image)
  uint32_t global_photons = 8192;   // pilot photons stored like the global map's
  uint32_t caustic_photons = 2048;  // pilot photons stored like the caustic map's (L S+ D)
  uint32_t shadow_photons = 8192;   // pilot shadow-map photons (for the shadow-map cost model)
  uint64_t max_emitted = 1 << 17;   // emission cap per pilot map
  /// Glossy surfaces below this roughness count as S for the eye (as pm follows them).
  float glossy_roughness = 0.2f;
  int max_depth = kMaxPathDepth;
  uint64_t seed = 0;
  /// The gathering pass's shadow-map settings, for the cost model.
  uint64_t shadow_map_photons = 100000;
  uint32_t shadow_k = 16;
  float max_radius = 0;   // metres; 0 = 5% of the scene's diagonal (as pm)
  void validate() const;  // throws std::invalid_argument
};

/// What the scene holds.
struct Inventory {
  size_t vertices = 0, triangles = 0;
  size_t materials = 0;
  size_t materials_by_kind[4] = {};  // indexed by MaterialKind
  size_t triangles_by_kind[4] = {};
  size_t emissive_materials = 0;
  size_t black_diffuse_materials = 0;  // Lambertian or glossy materials with a black base colour
  struct LightGroup {
    LightKind kind;
    size_t count = 0;
    Color power;  // W
  };
  std::vector<LightGroup> lights;  // one entry per kind present
  Color total_power;               // W
  Bounds bounds;
  size_t cameras = 0;
};

/// One path class in Heckbert's notation, as the camera sees it.
struct PathClass {
  std::string notation;  // e.g. "L S+ D E"
  std::string meaning;   // e.g. "caustics seen directly"
  bool present = false;
  std::string evidence;  // what the materials or the pilot showed
};

/// The pilot's raw figures.
struct PilotFigures {
  uint64_t eye_rays = 0;
  uint64_t eye_background = 0;            // left the scene
  uint64_t eye_emitter = 0;               // emitter seen directly (L E)
  uint64_t eye_emitter_via_specular = 0;  // ... through S surfaces (L S+ E)
  uint64_t eye_specular_first = 0;        // first hit S (ideal or near-ideal specular)
  uint64_t eye_diffuse = 0;               // first D hit seen directly
  uint64_t eye_diffuse_via_specular = 0;  // first D hit seen through S surfaces
  uint64_t eye_lambertian_lit = 0;        // visible D points that are non-black Lambertian
  uint64_t eye_glossy = 0;                // visible D points that are glossy
  uint64_t global_emitted = 0, global_stored = 0;
  uint64_t caustic_emitted = 0, caustic_stored = 0;
  uint64_t shadow_emitted = 0, shadow_stored = 0;
  // Pilot photons within a pilot pixel's footprint of a visible D point (each counted once).
  uint64_t direct_seen = 0, indirect_seen = 0, caustic_seen = 0;
  uint64_t direct_seen_via_specular = 0, indirect_seen_via_specular = 0,
           caustic_seen_via_specular = 0;
  uint64_t direct_seen_any = 0, indirect_seen_any = 0,
           caustic_seen_any = 0;  // directly or through S
  uint64_t direct_stored = 0,
           indirect_stored = 0;  // pilot global photons by class (L D; L ... D D)
  // Shadow-map cost model (docs/analysis.md).
  uint64_t shadow_points = 0;     // visible D points where a vote was taken
  uint64_t shadow_unanimous = 0;  // ... where the pilot shadow map's vote was unanimous
  double shadow_ray_cost_us = 0, shadow_vote_cost_us = 0;  // modelled costs, microseconds
  double seconds = 0;
};

struct SceneAnalysis {
  Inventory inventory;
  PilotFigures pilot;
  std::vector<PathClass> classes;
  bool specular_surfaces = false;  // ideal S materials on some triangle
  bool diffuse_surfaces = false;   // non-black D materials on some triangle
  bool glossy_surfaces = false;
  bool specular_seen = false;    // some pilot eye ray hit an S surface first
  bool caustics_seen = false;    // some L S+ D pilot photon lands where the camera sees
  bool indirect_seen = false;    // some L (S|D)* D D pilot photon lands where the camera sees
  bool lambertian_seen = false;  // the camera sees non-black Lambertian surfaces
  bool glossy_seen = false;
  /// The shadow map's modelled saving per next-event estimate, microseconds (negative: a loss).
  double shadow_map_saving_us = 0;
};

/// Analyses the scene as `camera` sees it. Deterministic for a given options.seed (timing
/// never enters a decision). Throws std::invalid_argument for invalid options.
SceneAnalysis analyse_scene(const Scene& scene, const PerspectiveCamera& camera,
                            const AnalysisOptions& options);

/// `auto|on|off` for one map or pass.
enum class Mode : uint8_t { Auto, On, Off };
Mode parse_mode(std::string_view text);  // throws std::invalid_argument
std::string_view mode_name(Mode m);

struct MapModes {
  Mode caustic_map = Mode::Auto, global_map = Mode::Auto, shadow_map = Mode::Auto;
  Mode irradiance_cache = Mode::Auto, lightmaps = Mode::Auto;
};

/// What the render method can use at all.
struct MethodNeeds {
  std::string method;             // its name, for reasons
  bool photon_maps = false;       // caustic / global / shadow maps
  bool irradiance_cache = false;  // final gathering with Ward's cache
  bool lightmaps = false;         // reads lightmaps (lightmap method, lightmap gather source)
};

struct Decision {
  std::string name;  // "caustic map", ...
  Mode mode = Mode::Auto;
  bool run = false;
  std::string reason;        // one line: why it runs or is skipped
  std::string line() const;  // "caustic map: skipped, scene has no ideal specular surface"
};

struct Decisions {
  Decision caustic_map, global_map, shadow_map, irradiance_cache, lightmaps, specular_recursion;
  std::vector<const Decision*> all() const {
    return {&caustic_map,      &global_map, &shadow_map,
            &irradiance_cache, &lightmaps,  &specular_recursion};
  }
};

/// Applies the modes to the analysis (nullopt: the method uses no maps and no analysis ran).
Decisions decide(const std::optional<SceneAnalysis>& analysis, const MapModes& modes,
                 const MethodNeeds& needs);

/// The analysis as stats (stderr summary and JSON): analysis.* figures, the classes and
/// the decisions as text entries.
void add_analysis_stats(Stats& stats, const SceneAnalysis& analysis);
void add_decision_stats(Stats& stats, const Decisions& decisions);

/// The report `caustic inspect` prints.
std::string format_inventory(const Inventory& inventory, const std::string& source);
std::string format_analysis(const SceneAnalysis& analysis);

}  // namespace caustic
