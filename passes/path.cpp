// Path tracing: L (S|D)* E. Next-event estimation and BSDF sampling combined with the power
// heuristic (or either alone: RenderOptions::strategy); Russian roulette after rr_depth bounces
// with survival probability equal to the path throughput's largest channel (capped at 0.95), or
// fractional termination (RenderOptions::termination, biased).
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

Color path_li(const EstimatorContext& ctx, Ray ray, const std::optional<SurfaceHit>& camera_hit, Sampler& sampler,
              RayCounts& rays) {
  const Scene& scene = ctx.scene;
  const LightSet& lights = scene.lights();
  const Strategy strategy = ctx.options.strategy;
  // Weight of emission found by a BSDF-sampled ray whose light-sampling density is pdf_light.
  auto bsdf_hit_weight = [strategy](float pdf_bsdf, float pdf_light) {
    if (strategy == Strategy::Bsdf) return 1.0f;
    if (strategy == Strategy::Light) return 0.0f;
    return power_heuristic(pdf_bsdf, pdf_light);
  };
  Color l, beta(1.0f);
  bool prev_delta = true;
  float prev_pdf = 0;
  Vec3 prev_p;
  for (int depth = 0;; ++depth) {
    auto hit = depth == 0 ? camera_hit : scene.intersect(ray);
    if (!hit) {
      Color bg = scene.background();
      if (!is_black(bg)) {
        float w = prev_delta ? 1.0f : bsdf_hit_weight(prev_pdf, lights.pdf_li_environment());
        l += beta * bg * w;
      }
      break;
    }
    Vec3 wo = -ray.d;
    Color le = scene.emitted(*hit, wo);
    if (!is_black(le)) {
      float w = prev_delta ? 1.0f
                           : bsdf_hit_weight(prev_pdf, lights.pdf_li_area(prev_p, hit->prim, hit->p, hit->ng));
      l += beta * le * w;
    }
    if (depth >= ctx.options.max_depth) break;

    Shading sh = shade(scene, *hit, wo);
    const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
    if (!sh.bsdf.is_delta() && strategy != Strategy::Bsdf)
      l += beta * direct_light(scene, *hit, sh, wo, sampler, dim, strategy == Strategy::Mis, rays);

    auto next = continue_path(sh, wo, sampler, dim, depth, ctx.options.rr_depth, beta, ctx.options.termination,
                              ctx.options.fractional_threshold);
    if (!next) break;
    beta = next->beta;
    prev_delta = next->delta;
    prev_pdf = next->pdf;
    prev_p = hit->p;
    ray = Scene::spawn(*hit, next->wi);
    ++rays.bounce;
  }
  return l;
}

}  // namespace caustic
