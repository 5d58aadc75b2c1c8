// Raycasting: L D E. Emission seen directly plus one light sample at the first hit.
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

void raycast_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                RayCounts& rays) {
  const Scene& scene = ctx.scene;
  each_sample(samples, sampler, [&](const CameraSample& c) {
    const auto& hit = c.hit;
    if (!hit) return scene.background();
    Vec3 wo = -c.ray.d;
    Color l = scene.emitted(*hit, wo);
    Shading sh = shade(scene, *hit, wo);
    if (!sh.bsdf.is_delta())
      l += direct_light(scene, *hit, sh, wo, sampler, dims::bounce(0), false, rays);
    return l;
  });
}

}  // namespace caustic
