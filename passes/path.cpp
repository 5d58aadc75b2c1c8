// Path tracing, L (S|D)* E: the reference integrator, one path at a time with single rays.
//
// At every vertex: the emission the last bounce found (weighted against light sampling by
// emission_weight), next-event estimation at non-delta BSDFs (one light sample, its shadow
// ray, the power heuristic against BSDF sampling unless RenderOptions::strategy says
// otherwise), then a BSDF sample continues the path, and Russian roulette (or fractional
// termination) decides from rr_depth on whether it goes on (continue_path, passes/shading.h).
// Random numbers come from the sampler's dimensions of each bounce (docs/sampling.md).
//
// The renderer runs the same estimator in passes/path_lanes.cpp, sixteen paths in lockstep;
// that engine must compute, for every path, bit for bit what path_li_one computes (the
// PathLanes tests), so this file is the specification and the lane engine an optimisation.
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

Color path_li_one(const Scene& scene, const RenderOptions& o, const CameraSample& c,
                  Sampler& sampler, RayCounts& rays) {
  sampler.start(c.id.x, c.id.y, c.id.index);
  const LightSet& lights = scene.lights();
  const bool mis = o.strategy == Strategy::Mis;
  Color l;
  EyePathState st;  // throughput, eta^2 product and what the emission MIS weight needs
  Ray ray = c.ray;
  std::optional<SurfaceHit> hit = c.traced ? c.hit : scene.intersect(ray);
  for (int depth = 0;; ++depth) {
    if (!hit) {
      const Color bg = scene.background();
      if (!is_black(bg))
        l += st.beta * bg * emission_weight(o.strategy, st.prev_delta, st.prev_pdf, [&] {
               return lights.pdf_li_environment();
             });
      return l;
    }
    const Vec3 wo = -ray.d;
    const Color le = scene.emitted(*hit, wo);
    if (!is_black(le))
      l += st.beta * le * emission_weight(o.strategy, st.prev_delta, st.prev_pdf, [&] {
             return lights.pdf_li_area(st.prev_p, hit->prim, hit->p, hit->ng);
           });
    if (depth >= o.max_depth) return l;
    const Shading sh = shade(scene, *hit, wo);
    const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
    Color direct;
    if (!sh.bsdf.is_delta() && o.strategy != Strategy::Bsdf)
      if (auto d = sample_direct_light(scene, *hit, sh, wo, sampler, dim, mis)) {
        ++rays.shadow;
        if (!scene.occluded(d->shadow)) direct = st.beta * d->value;
      }
    const auto next = continue_path(sh, wo, sampler, dim, depth, o.rr_depth, st.beta, st.eta_scale,
                                    o.termination, o.fractional_threshold);
    if (!is_black(direct)) l += direct;
    const auto spawned = st.advance(next, *hit);
    if (!spawned) return l;
    ray = *spawned;
    ++rays.bounce;
    hit = scene.intersect(ray);
  }
}

}  // namespace caustic
