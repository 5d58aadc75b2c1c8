// Per-sample radiance estimators of the gathering passes (one per file), and the light
// tracer, which drives its own loop because it splats.
#pragma once

#include <span>
#include <vector>

#include "core/sampler.h"
#include "core/scene.h"
#include "passes/pass.h"

namespace caustic {

class PhotonMapping;

struct EstimatorContext {
  const Scene& scene;
  const RenderOptions& options;
  const PhotonMapping* pm = nullptr;  // the maps and cache of pm / pm-direct (passes/pm.h)
};

// Each estimator takes the camera ray together with its closest hit (nullopt: it left the
// scene), which the render driver traces for several samples at once as a coherent packet
// (Scene::intersect_packet).

/// L D E: emission seen directly plus direct light at the first hit.
Color raycast_li(const EstimatorContext& ctx, Ray ray, const std::optional<SurfaceHit>& hit, Sampler& sampler,
                 RayCounts& rays);
/// L [D] S* E: emission and direct light at diffuse hits, recursion through ideal specular.
Color whitted_li(const EstimatorContext& ctx, Ray ray, const std::optional<SurfaceHit>& hit, Sampler& sampler,
                 RayCounts& rays);

/// One camera sample for a packet estimator: the sampler sample it is, its camera ray and
/// that ray's hit; `radiance` receives the estimate.
struct CameraSample {
  uint32_t x = 0, y = 0;
  uint64_t index = 0;
  Ray ray;
  std::optional<SurfaceHit> hit;
  Color radiance;
};

/// L (S|D)* E: unidirectional path tracing, light sampling + BSDF sampling with MIS, for up to
/// Scene::kPacketSize camera samples at once. Their paths advance in lockstep, one bounce per
/// step, so that each step's shadow rays and bounce rays are traced as packets; every path's
/// value is what it would be alone (its random numbers are its own sampler sample's).
void path_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler, RayCounts& rays);

/// pm / pm-direct: the per-sample estimator lives in passes/pm.h (pm_li), because it also
/// reports components for the film layers and counters.

/// A light-tracing contribution to one pixel (index y * width + x).
struct Splat {
  uint32_t pixel;
  Color value;
};

/// Light tracing: traces the light path of sampler sample (px, py, index) (the pixel only
/// seeds the sampler; the path lands wherever it projects) and appends its camera
/// connections to `out`.
void light_trace(const EstimatorContext& ctx, const PerspectiveCamera& camera, Sampler& sampler, RayCounts& rays,
                 std::vector<Splat>& out);

}  // namespace caustic
