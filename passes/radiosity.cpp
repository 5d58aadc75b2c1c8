// The radiosity pass and its estimator: whitted's recursion through ideal specular surfaces,
// next-event estimation at diffuse hits (unless direct light comes from the lightmaps too), and
// the indirect diffuse light read from the radiosity lightmaps. Glossy surfaces are patches of
// their albedo, so they read the lightmaps as Lambertian ones would (a diffuse approximation).
#include "passes/radiosity.h"

#include <cstdio>
#include <string>

#include "passes/estimators.h"
#include "passes/lightmap.h"
#include "passes/shading.h"

namespace caustic {

RadiosityLightmaps radiosity_lightmaps(const Scene& scene, const RadiosityOptions& options,
                                       Stats& stats, bool quiet) {
  options.validate();
  RadiosityLightmaps out{prepare_lightmaps(scene.data(), options.lightmap, stats, quiet), {}};
  const radiosity::RadiosityReport& r = out.report =
      radiosity::solve_radiosity(scene, out.maps, options, quiet);
  stats.add_seconds("radiosity: elements", r.elements_seconds);
  stats.add_seconds("radiosity: links", r.links_seconds);
  stats.add_seconds("radiosity: solve", r.solve_seconds);
  stats.add_seconds("radiosity: gather", r.gather_seconds);
  stats.add_text("radiosity.solver", std::string(radiosity::solver_name(options.solver)),
                 "radiosity: solver");
  stats.add_text("radiosity.links_kind", options.hierarchical ? "hierarchical" : "full matrix",
                 "radiosity: links");
  stats.add("radiosity.patches", double(r.leaves), "texels", "radiosity: patches (leaf cells)");
  stats.add("radiosity.cells", double(r.cells), "cells", "radiosity: cells (all levels)");
  stats.add("radiosity.links", double(r.links), "links", "radiosity: links");
  stats.add("radiosity.passes", r.passes, "passes", "radiosity: refinement passes");
  stats.add("radiosity.iterations", r.iterations, "iterations", "radiosity: solver iterations");
  stats.add("radiosity.residual", r.residual, "", "radiosity: final residual (of emitted power)");
  stats.add("radiosity.unshot", r.history.empty() ? 0.0 : r.history.back().unshot, "W",
            "radiosity: final unshot energy");
  if (!r.converged)
    std::fprintf(stderr,
                 "caustic: warning: radiosity stopped at residual %.3g, above its tolerance %.3g "
                 "(the iteration or time budget ran out); %s\n",
                 r.residual, options.tolerance,
                 r.tail_rate > 0 ? ("the rest of the series was extrapolated at rate " +
                                    std::to_string(r.tail_rate))
                                       .c_str()
                 : options.solver == radiosity::SolverKind::Shooting
                     ? "the ambient term stands for what is unshot"
                     : "the solution is short of the light still to come");
  stats.add("radiosity.converged", r.converged ? 1 : 0, "", "radiosity: reached the tolerance");
  stats.add("radiosity.tail_rate", r.tail_rate, "",
            "radiosity: extrapolation rate when stopped early (0: none)");
  stats.add("radiosity.form_factor_pairs", double(r.pairs), "pairs",
            "radiosity: node pairs estimated");
  stats.add("radiosity.shadow_rays", double(r.rays), "rays", "radiosity: shadow rays");
  size_t iterations = 0;
  for (const radiosity::RadiosityReport::Pass& p : r.pass_history) iterations += p.history.size();
  stats.add_json("radiosity.history", radiosity_history_json(r),
                 std::to_string(iterations) + " iterations in " +
                     std::to_string(r.pass_history.size()) +
                     " solves (residual and unshot energy of each in the JSON stats)",
                 "radiosity: history");
  stats.add("radiosity.leaf_form_factors", double(r.leaf_factors), "factors",
            "radiosity: exact per-leaf form factors");
  stats.add("radiosity.emitted", r.emitted, "W", "radiosity: emitted power");
  stats.add("radiosity.absorbed", r.absorbed, "W", "radiosity: absorbed power");
  stats.add("radiosity.escaped", r.escaped, "W", "radiosity: escaped power");
  return out;
}

namespace {

constexpr int kMaxSpecularDepth = 12;
constexpr float kMinThroughput = 1e-3f;

/// The radiosity lightmaps' contribution at a non-delta hit: albedo / pi times the irradiance
/// of `layer` on wo's side (glossy surfaces: their albedo toward wo).
Color lightmap_light(const Lightmaps& maps, const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                     LightmapLayer layer) {
  const Color albedo = sh.bsdf.kind == MaterialKind::Lambertian
                           ? sh.bsdf.color
                           : sh.bsdf.albedo_hint(sh.frame.to_local(wo));
  if (is_black(albedo)) return {};
  return albedo * kInvPi * maps.irradiance(hit.prim, hit.bary.x, hit.bary.y, wo, layer);
}

Color trace(const EstimatorContext& ctx, const Ray& ray, const std::optional<SurfaceHit>& hit,
            Sampler& sampler, RayCounts& rays, int depth, Color throughput) {
  const Scene& scene = ctx.scene;
  if (!hit) return scene.background();
  const Vec3 wo = -ray.d;
  Color l = scene.emitted(*hit, wo);
  const Shading sh = shade(scene, *hit, wo);
  const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
  if (!sh.bsdf.is_delta()) {
    if (ctx.options.radiosity.direct_from_lightmap)
      return l + lightmap_light(*ctx.radiosity, *hit, sh, wo, LightmapLayer::Full);
    return l + direct_light(scene, *hit, sh, wo, sampler, dim, false, rays) +
           lightmap_light(*ctx.radiosity, *hit, sh, wo, LightmapLayer::Indirect);
  }
  if (depth >= std::min(ctx.options.max_depth, kMaxSpecularDepth)) return l;
  // Both ideal branches, as whitted: reflection (u_lobe 0) and refraction (u_lobe -> 1).
  const Vec3 wo_l = sh.frame.to_local(wo);
  auto first = sh.bsdf.sample(wo_l, 0.0f, {0.5f, 0.5f});
  auto second = sh.bsdf.sample(wo_l, 0x1.fffffep-1f, {0.5f, 0.5f});
  if (first && second && first->transmission == second->transmission) second.reset();
  for (const auto& s : {first, second}) {
    if (!s) continue;
    const float p = second ? s->pdf : 1.0f;
    const Color w = s->weight * p;
    const Color t = throughput * w;
    if (max_component(t) < kMinThroughput) continue;
    const Vec3 wi = sh.frame.to_world(s->wi);
    if (!geometric_ok(wo, wi, sh.ng, s->transmission)) continue;
    ++rays.bounce;
    const Ray next = Scene::spawn(*hit, wi);
    l += w * trace(ctx, next, scene.intersect(next), sampler, rays, depth + 1, t);
  }
  return l;
}

}  // namespace

void radiosity_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                  RayCounts& rays) {
  each_sample(samples, sampler, [&](const CameraSample& c) {
    return trace(ctx, c.ray, c.hit, sampler, rays, 0, Color(1.0f));
  });
}

nlohmann::json radiosity_history_json(const radiosity::RadiosityReport& r) {
  nlohmann::json history = nlohmann::json::array();
  for (const radiosity::RadiosityReport::Pass& p : r.pass_history) {
    nlohmann::json its = nlohmann::json::array();
    for (const radiosity::Iteration& it : p.history)
      its.push_back({{"iteration", it.iteration},
                     {"residual", it.residual},
                     {"unshot_W", it.unshot},
                     {"seconds", it.seconds}});
    history.push_back({{"pass", p.pass}, {"links", p.links}, {"iterations", its}});
  }
  return history;
}

}  // namespace caustic
