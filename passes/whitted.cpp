// Whitted ray tracing: L [D] S* E. Emission, direct light at non-ideal hits (glossy ones
// included, by light sampling only), and deterministic branching into both the reflected and
// the refracted ray at ideal specular surfaces. Branches stop at min(max depth, 12) or when
// their throughput falls below 1e-3 (a bias Whitted's method accepts by design).
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

namespace {

constexpr int kMaxWhittedDepth = 12;
constexpr float kMinThroughput = 1e-3f;

Color trace(const EstimatorContext& ctx, const Ray& ray, const std::optional<SurfaceHit>& hit,
            Sampler& sampler, RayCounts& rays, int depth, Color throughput) {
  const Scene& scene = ctx.scene;
  if (!hit) return scene.background();
  Vec3 wo = -ray.d;
  Color l = scene.emitted(*hit, wo);
  Shading sh = shade(scene, *hit, wo);
  uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
  if (!sh.bsdf.is_delta()) return l + direct_light(scene, *hit, sh, wo, sampler, dim, false, rays);
  if (depth >= std::min(ctx.options.max_depth, kMaxWhittedDepth)) return l;
  // Both ideal branches: u_lobe = 0 picks reflection (unless Fresnel is 0), u_lobe -> 1
  // refraction (unless total internal reflection). pdf is the branch's discrete probability.
  Vec3 wo_l = sh.frame.to_local(wo);
  auto first = sh.bsdf.sample(wo_l, 0.0f, {0.5f, 0.5f});
  auto second = sh.bsdf.sample(wo_l, 0x1.fffffep-1f, {0.5f, 0.5f});
  if (first && second && first->transmission == second->transmission) second.reset();
  for (const auto& s : {first, second}) {
    if (!s) continue;
    float p = second ? s->pdf : 1.0f;  // one branch only: it carries all the energy
    Color w = s->weight * p;
    Color t = throughput * w;
    if (max_component(t) < kMinThroughput) continue;
    Vec3 wi = sh.frame.to_world(s->wi);
    if (!geometric_ok(wo, wi, sh.ng, s->transmission)) continue;
    ++rays.bounce;
    Ray next = Scene::spawn(*hit, wi);
    l += w * trace(ctx, next, scene.intersect(next), sampler, rays, depth + 1, t);
  }
  return l;
}

}  // namespace

void whitted_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                RayCounts& rays) {
  each_sample(samples, sampler, [&](const CameraSample& c) {
    return trace(ctx, c.ray, c.hit, sampler, rays, 0, Color(1.0f));
  });
}

}  // namespace caustic
