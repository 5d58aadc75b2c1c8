// The render passes' shared entry point: options in, a film and stats out.
#pragma once

#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "core/film.h"
#include "core/scene.h"
#include "core/stats.h"
#include "passes/options.h"

namespace caustic {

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

/// One (s, t) strategy's share of a bdpt render (BdptOptions::strategy_images): s light
/// vertices, t camera vertices, its image with and without its MIS weight (linear RGB).
struct StrategyImage {
  int s = 0, t = 0;
  Image weighted, unweighted;
};

struct RenderResult {
  Film film;
  Stats stats;
  uint64_t samples_per_pixel = 0;
  RayCounts rays;
  std::vector<StrategyImage> strategies;  // bdpt with strategy images only
};

/// Renders with the chosen method. Threads come from the caller's TBB arena.
RenderResult render(const Scene& scene, const PerspectiveCamera& camera,
                    const RenderOptions& options);

}  // namespace caustic
