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

namespace caustic {

enum class Method { Raycast, Whitted, Path, Light };
Method parse_method(std::string_view name);  // throws std::invalid_argument
std::string_view method_name(Method m);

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
};

/// Rays traced, by kind; filled by each pass per tile and summed.
struct RayCounts {
  uint64_t camera = 0, bounce = 0, shadow = 0;
  uint64_t total() const { return camera + bounce + shadow; }
  RayCounts& operator+=(const RayCounts& o) {
    camera += o.camera;
    bounce += o.bounce;
    shadow += o.shadow;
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
