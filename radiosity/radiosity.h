// Radiosity as a way to fill the lightmaps: elements from the lightmap texels, links (the full
// matrix or hierarchical), a solver, then a gather at every texel, written into the lightmaps'
// full layer (all irradiance) and indirect layer (without the light that came straight from an
// emitter). Lights that are no patches (point, spot and directional lights, the constant
// environment) enter as the exitance their first reflection adds. Ideal specular surfaces are
// no patches: they block light, and what they would redirect is lost (the classical limit).
// See docs/radiosity.md.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene.h"
#include "lightmaps/lightmap.h"
#include "radiosity/solver.h"

namespace caustic::radiosity {

struct RadiosityOptions {
  SolverKind solver = SolverKind::Jacobi;
  double tolerance = 1e-4;         // residual (unshot power over emitted power) to stop at
  uint32_t max_iterations = 1000;  // iteration budget of each solve
  double time_budget = 0;          // seconds per solve; 0 = none
  bool hierarchical = true;        // hierarchical links (else the full leaf-to-leaf matrix)
  /// The BF oracle's threshold: links are split while they carry more than this fraction of
  /// the power the patches send out (emitted and reflected; the emitted power at the first
  /// pass).
  double refine = 5e-5;
  /// Refinement passes of hierarchical radiosity: link, solve, re-link with the new radiosities
  /// and solve again, this many times in all (1..16).
  int passes = 3;
  int points_per_side = 1;  // leaf quadrature: a points_per_side^2 grid over each texel (1..4)
  /// Render: read direct light from the lightmaps too (else next-event estimation per pixel,
  /// and only the indirect layer from the lightmaps).
  bool direct_from_lightmap = false;
  /// The atlas: texel density or budget. The solve's cost grows with the texels (the per-leaf
  /// form factors about linearly), and on the diffuse Cornell box 16384 texels render as
  /// accurately as 65536 (docs/radiosity.md), so the budget is a quarter of the lightmaps'.
  LightmapOptions lightmap = [] {
    LightmapOptions o;
    o.atlas.texel_budget = kDefaultTexels;
    return o;
  }();
  static constexpr uint64_t kDefaultTexels = 16384;
  void validate() const;  // throws std::invalid_argument naming the field
};

/// What a radiosity solution cost and how it balances.
struct RadiosityReport {
  std::vector<Iteration> history;  // the last solve's iterations
  /// Every solve: its refinement pass (1, 2, ...), its links and its iterations.
  struct Pass {
    uint32_t pass = 0;
    uint64_t links = 0;
    std::vector<Iteration> history;
  };
  std::vector<Pass> pass_history;
  std::vector<uint64_t> links_per_pass;
  uint64_t cells = 0, leaves = 0, links = 0;
  uint64_t pairs = 0, rays = 0, evaluations = 0;  // link estimation: node pairs, shadow rays,
                                                  // point-to-node form factors
  uint64_t leaf_factors = 0;                      // exact per-leaf form factors of the last system
  uint64_t leaf_factors_computed = 0;   // ... computed over all passes (the rest were cached)
  uint32_t passes = 0, iterations = 0;  // refinement passes, solver iterations in all
  double elements_seconds = 0, links_seconds = 0, solve_seconds = 0, gather_seconds = 0;
  double emitted = 0, absorbed = 0, escaped = 0;  // W (mean of R, G, B)
  double residual = 0;                            // the last solve's
  Color ambient;                                  // shooting's ambient irradiance, W/m^2
  double tail_rate = 0;   // the gathering solvers' extrapolation rate when stopped early (0: none)
  bool converged = true;  // the last solve reached the tolerance
};

/// Solves radiosity on the texels of `maps` (built on scene.data()) and writes the
/// irradiance of every texel into them. Throws std::invalid_argument for invalid options or a
/// scene without a diffuse surface.
RadiosityReport solve_radiosity(const Scene& scene, Lightmaps& maps, const RadiosityOptions& o,
                                bool quiet);

}  // namespace caustic::radiosity
