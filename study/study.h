// The bias-and-variance study: R independent repeats of each method variant at each budget,
// measured against a reference (docs/study.md). Renders go through passes/pass.h's render(),
// the entry point `caustic render` uses.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "passes/pass.h"
#include "passes/plan.h"
#include "study/metrics.h"

namespace caustic::study {

/// Seconds of wall time per render (equal time) or samples per pixel (equal samples).
enum class BudgetKind { Seconds, Samples };

/// One configuration under study: a method and its settings. spp, time_budget and seed are
/// set per render.
struct Variant {
  std::string label;         // "path", "pm photons=40k", ...
  std::string param, value;  // the swept parameter and its value; empty when none
  RenderOptions options;
  MapModes maps;  // photon-mapping methods: which maps run (passes/plan.h); auto by default
};

struct ReferenceSpec {
  enum class Kind { Render, File, Analytic };
  Kind kind = Kind::Render;
  std::string file;   // File: an EXR of the same size (a variance.R/G/B layer gives its noise)
  double value = 0;   // Analytic: the exact radiance of every pixel and channel
  double amount = 0;  // Render (path, MIS, RR): seconds or spp as the budgets; 0 = 20 x the largest
  int max_depth = kMaxPathDepth;  // Render: path's --max-depth (a depth-limited comparison)
};

/// Seed of repeat r: seed + r; the rendered reference uses seed + kReferenceSeedOffset.
inline constexpr uint64_t kReferenceSeedOffset = 1000000007;

struct StudySpec {
  std::string title;   // shown in the report
  std::string preset;  // the preset's name, or empty
  std::string scene;   // .gltf / .glb path
  std::string camera;  // camera name; empty = the first
  int width = 64,
      height = 0;  // pixels; one of them 0: from the other and the camera's aspect ratio
  std::vector<Variant> variants;
  BudgetKind budget_kind = BudgetKind::Seconds;
  std::vector<double> budgets;
  int repeats = 4;
  uint64_t seed = 0;
  ReferenceSpec reference;
  bool quiet = false;
  Traversal traversal = Traversal::Robust;  // Embree's traversal mode for every render
  /// Throws std::invalid_argument for an unusable spec.
  void validate() const;
};

struct PassTime {
  std::string name;
  double seconds = 0;  // mean over the repeats
};

/// One variant at one budget: figures over its repeats.
struct Row {
  std::string variant, method, param, value;
  double budget = 0;
  ErrorFigures err;
  double seconds = 0;  // mean wall time of one render (render() call, shooting included)
  double seconds_min = 0, seconds_max = 0;
  double spp = 0;         // mean samples per pixel reached
  double efficiency = 0;  // 1 / (mse * seconds); 0 when mse <= 0 (not measurable)
  std::vector<PassTime> passes;
  bool pareto = false;            // no other row has both lower mse and lower seconds
  Rgb first_image;                // repeat 0, for the report
  std::vector<double> error_map;  // per-pixel MSE
};

struct ReferenceInfo {
  std::string kind;         // "analytic", "file", "render"
  std::string description;  // one line for the report
  double seconds = 0, spp = 0;
  double noise = 0;  // mean variance of the reference's pixels (radiance²)
  bool noise_known = true;
  double mean = 0;
};

struct StudyResult {
  StudySpec spec;
  int width = 0, height = 0;
  ReferenceInfo reference_info;
  Rgb reference_image;
  std::vector<Row> rows;
  double total_seconds = 0;
};

/// Runs every render of the study (progress bar on stderr unless spec.quiet). Throws
/// std::invalid_argument for a bad spec, SceneError for a bad scene, std::runtime_error for an
/// unreadable reference.
StudyResult run_study(const StudySpec& spec);

/// Sets Row::pareto over all rows (the accuracy-cost front: MSE against seconds).
void mark_pareto(std::vector<Row>& rows);

}  // namespace caustic::study
