// Per-sample radiance estimators of the gathering passes (one per file), and the light
// tracer, which drives its own loop because it splats.
#pragma once

#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "core/sampler.h"
#include "core/scene.h"
#include "passes/pass.h"

namespace caustic {

class PhotonMapping;
class Lightmaps;
class BidirectionalPass;
class StrategySink;

struct EstimatorContext {
  const Scene& scene;
  const RenderOptions& options;
  const PhotonMapping* pm = nullptr;         // the maps and cache of pm / pm-direct (passes/pm.h)
  const Lightmaps* radiosity = nullptr;      // radiosity's solution (passes/radiosity.h)
  const BidirectionalPass* bidir = nullptr;  // bdpt and vcm (below)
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
/// L (S|D)* E to a fixed depth: Cook's distribution ray tracing, a fan-out of
/// DistributionOptions::branching BSDF samples at every non-ideal vertex (passes/distribution.cpp).
void distribution_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                     RayCounts& rays);
/// The number of rays one camera sample of `distribution` traces at most (all vertices
/// non-specular): 1 + (1 + N) (N^D - 1) / (N - 1) for branching N and depth D (infinite when
/// that overflows a double).
double distribution_rays_per_sample(uint32_t branching, int depth);
/// The depth distribution renders to: RenderOptions::max_depth, or the method's own default
/// when that says "no limit".
int distribution_depth(const RenderOptions& options);
/// Throws std::invalid_argument, with the estimated ray count, when a distribution render of
/// width x height would trace more than kDistributionForceRays rays and options say no force.
void check_distribution_cost(const RenderOptions& options, int width, int height);

/// pm, pm-direct and lightmap: the per-sample estimator is PhotonMapping::li (passes/pm.h),
/// because it also reports components for the film layers and counters.

/// A light-tracing contribution to one pixel (index y * width + x).
struct Splat {
  uint32_t pixel;
  Color value;
};

/// bdpt and vcm (passes/bdpt.cpp, passes/vcm.cpp): what the render driver asks of them. Each
/// camera sample's radiance comes from li(); their light paths' camera connections (t = 1) are
/// splats, merged in tile order like the light tracer's (film pixel = splats / light paths).
class BidirectionalPass {
 public:
  virtual ~BidirectionalPass() = default;
  /// Most samples per pixel in one round (vcm: one iteration).
  virtual uint32_t max_round() const = 0;
  /// Before the round of samples first .. first + count - 1 (vcm traces the iteration's light
  /// paths and builds its merging grid); splats to add, per tile in tile order (or none).
  virtual std::vector<std::vector<Splat>> prepare(uint64_t first, uint32_t count,
                                                  RayCounts& rays) = 0;
  /// The radiance camera sample `id` (the sampler started at it) brings to its pixel, the
  /// camera ray through `raster` (counted by the caller); t = 1 splats appended to `splats`.
  virtual Color li(Sampler& sampler, SampleId id, Vec2 raster, RayCounts& rays,
                   std::vector<Splat>& splats, StrategySink* sink) const = 0;
  /// The method's own figures (after the render).
  virtual void add_stats(Stats& stats, uint64_t samples_per_pixel) const = 0;
};
std::unique_ptr<BidirectionalPass> make_bdpt(const Scene& scene, const PerspectiveCamera& camera,
                                             const RenderOptions& options);
std::unique_ptr<BidirectionalPass> make_vcm(const Scene& scene, const PerspectiveCamera& camera,
                                            const RenderOptions& options);

/// mlt renders with its own loop (Markov chains, not tiles; passes/mlt.cpp), called by
/// render(): the bootstrap, then rounds of mutations of every chain, splats merged in chain
/// order.
RenderResult render_mlt(const Scene& scene, const PerspectiveCamera& camera,
                        const RenderOptions& options);

/// Light tracing: traces the light path of sampler sample (px, py, index) (the pixel only
/// seeds the sampler; the path lands wherever it projects) and appends its camera
/// connections to `out`.
void light_trace(const EstimatorContext& ctx, const PerspectiveCamera& camera, Sampler& sampler,
                 RayCounts& rays, std::vector<Splat>& out);

}  // namespace caustic
