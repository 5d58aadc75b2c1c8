// Per-sample radiance estimators of the gathering passes (one per file), and the light
// tracer, which drives its own loop because it splats.
#pragma once

#include <span>
#include <utility>
#include <vector>

#include "core/sampler.h"
#include "core/scene.h"
#include "passes/pass.h"

namespace caustic {

class PhotonMapping;
class Lightmaps;

struct EstimatorContext {
  const Scene& scene;
  const RenderOptions& options;
  const PhotonMapping* pm = nullptr;     // the maps and cache of pm / pm-direct (passes/pm.h)
  const Lightmaps* radiosity = nullptr;  // radiosity's solution (passes/radiosity.h)
};

/// One camera sample: the sampler sample it is, its camera ray and that ray's closest hit
/// (nullopt: it left the scene); `radiance` receives the estimate. The render driver hands an
/// estimator up to Scene::kPacketSize consecutive samples with their camera rays traced as one
/// coherent packet (Scene::intersect_packet), or, to an estimator that traces them itself
/// (traces_camera_rays), up to 2 * Scene::kPacketSize untraced ones.
struct CameraSample {
  SampleId id;
  Ray ray;
  std::optional<SurfaceHit> hit;
  Color radiance;
  /// False: `hit` is not filled in and the estimator traces `ray` itself (path_li does, into
  /// its own hit layout; see traces_camera_rays).
  bool traced = true;
};

/// Whether the estimator of `method` takes untraced camera samples (CameraSample::traced
/// false) and traces their rays itself, in coherent packets of Scene::kPacketSize.
bool traces_camera_rays(Method method);

/// Every gathering estimator has this form: the radiance of each sample of a packet (at most
/// Scene::kPacketSize, or twice that for path_li). Each sample's value is what it would be alone:
/// it draws its own sampler sample's numbers (the estimator starts the sampler at each sample).
using PacketEstimator = void (*)(const EstimatorContext& ctx, std::span<CameraSample> samples,
                                 Sampler& sampler, RayCounts& rays);

/// A packet estimator made of a one-sample one: sets each sample's radiance to `one(sample)`,
/// in turn, with the sampler started at that sample.
template <typename One>
void each_sample(std::span<CameraSample> samples, Sampler& sampler, One one) {
  for (CameraSample& c : samples) {
    sampler.start(c.id.x, c.id.y, c.id.index);
    c.radiance = one(std::as_const(c));
  }
}

/// L D E: emission seen directly plus direct light at the first hit.
void raycast_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                RayCounts& rays);
/// L [D] S* E: emission and direct light at diffuse hits, recursion through ideal specular.
void whitted_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                RayCounts& rays);
/// L (S|D)* E: unidirectional path tracing, light sampling + BSDF sampling with MIS, for one
/// camera sample, with single rays (passes/path.cpp): the reference the lane engine equals.
/// The sampler is started at c.id; c.hit is used when c.traced.
Color path_li_one(const Scene& scene, const RenderOptions& options, const CameraSample& c,
                  Sampler& sampler, RayCounts& rays);
/// path_li_one for up to 16 samples at once (passes/path_lanes.cpp): the paths advance in
/// lockstep, one bounce per step, so that each step's shadow rays and bounce rays are traced
/// as packets too. Each sample's radiance is what path_li_one computes for it.
void path_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
             RayCounts& rays);

/// L [D] S* E as whitted, with the indirect diffuse light at each diffuse hit read from the
/// radiosity lightmaps in ctx.radiosity (and the direct light too with
/// RadiosityOptions::direct_from_lightmap; passes/radiosity.cpp).
void radiosity_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                  RayCounts& rays);

/// pm, pm-direct and lightmap: the per-sample estimator is PhotonMapping::li (passes/pm.h),
/// because it also reports components for the film layers and counters.

/// A light-tracing contribution to one pixel (index y * width + x).
struct Splat {
  uint32_t pixel;
  Color value;
};

/// Light tracing: traces the light path of sampler sample (px, py, index) (the pixel only
/// seeds the sampler; the path lands wherever it projects) and appends its camera
/// connections to `out`.
void light_trace(const EstimatorContext& ctx, const PerspectiveCamera& camera, Sampler& sampler,
                 RayCounts& rays, std::vector<Splat>& out);

}  // namespace caustic
