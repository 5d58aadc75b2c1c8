// Shading helpers shared by the gathering passes: the local frame at a hit, the geometric
// validity of a direction, next-event estimation, the MIS weight of emission that a BSDF
// sample finds, and the continuation of a radiance path (its Russian roulette).
#pragma once

#include "core/mis.h"
#include "core/roulette.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "passes/pass.h"

namespace caustic {

struct Shading {
  Frame frame;  // shading frame (n = shading normal, turned toward wo for two-sided BSDFs)
  Vec3 ng;      // geometric normal, turned like the frame
  Bsdf bsdf;
};

/// (The BSDF is built in place and the result is named, so that no copy of it is made: a
/// copy read back at once, in wider pieces than it was written, stalls store forwarding.)
inline Shading shade(const Scene& scene, const SurfaceHit& hit, Vec3 wo) {
  Shading s{Frame(), hit.ng, scene.bsdf(hit)};
  Vec3 ns = hit.ns;
  if (!s.bsdf.has_transmission() && dot(wo, s.ng) < 0) {
    s.ng = -s.ng;
    ns = -ns;
  }
  s.frame = Frame(ns);
  return s;
}

/// The MIS weight of emission (an emitter or the background) that a BSDF-sampled ray found,
/// against light sampling at the vertex the ray left: 1 after an ideal specular bounce (no
/// light sample competes) and with Strategy::Bsdf, 0 with Strategy::Light (light sampling
/// counts it), else the power heuristic of the BSDF's density against `pdf_light()`, the
/// density light sampling would have drawn the same point with (called only then: it costs a
/// light lookup). Every estimator that adds emission found by a BSDF sample weights it here.
template <typename PdfLight>
inline float emission_weight(Strategy strategy, bool prev_delta, float pdf_bsdf,
                             PdfLight pdf_light) {
  if (prev_delta || strategy == Strategy::Bsdf) return 1.0f;
  if (strategy == Strategy::Light) return 0.0f;
  return power_heuristic(pdf_bsdf, pdf_light());
}

/// GGX surfaces smoother than the photon mapper's glossy threshold (alpha below
/// `glossy_alpha`) are followed like ideal specular ones.
inline bool near_specular(const Bsdf& b, float glossy_alpha) {
  return b.kind == MaterialKind::Glossy && b.alpha < glossy_alpha;
}

/// What a shadow ray would answer, when something already knows it (the shadow map).
enum class Visibility { Trace, Lit, Shadowed };

/// A light sample that contributes if nothing blocks `shadow`.
struct LightContribution {
  Ray shadow;
  Color value;  // f * Li * MIS weight / pdf
};

/// The sampling half of next-event estimation at a non-delta hit: one light sample (light
/// and point from u, LightSet::choose), the BSDF toward it, optional MIS against BSDF
/// sampling, and the shadow ray that decides it. nullopt when the sample cannot contribute.
inline std::optional<LightContribution> sample_direct_light(const Scene& scene,
                                                            const SurfaceHit& hit,
                                                            const Shading& sh, Vec3 wo, Vec2 u,
                                                            bool mis) {
  auto ls = scene.lights().sample_li(hit.p, u);
  if (!ls || is_black(ls->li) || !(ls->pdf > 0)) return std::nullopt;
  bool transmission = dot(ls->wi, sh.ng) * dot(wo, sh.ng) < 0;
  if (transmission && !sh.bsdf.has_transmission()) return std::nullopt;
  Vec3 wo_l = sh.frame.to_local(wo), wi_l = sh.frame.to_local(ls->wi);
  Color f = sh.bsdf.eval(wo_l, wi_l);
  if (is_black(f)) return std::nullopt;
  float w = (mis && !ls->delta) ? power_heuristic(ls->pdf, sh.bsdf.pdf(wo_l, wi_l)) : 1.0f;
  Ray shadow = std::isinf(ls->dist)
                   ? Scene::spawn(hit, ls->wi)
                   : Scene::spawn_to(hit, ls->p_light, ls->n_light, ls->p_light_error);
  return LightContribution{shadow, f * ls->li * (w / ls->pdf)};
}

/// sample_direct_light with the light dimensions of the bounce starting at `bounce_dim`.
inline std::optional<LightContribution> sample_direct_light(const Scene& scene,
                                                            const SurfaceHit& hit,
                                                            const Shading& sh, Vec3 wo,
                                                            Sampler& sampler, uint32_t bounce_dim,
                                                            bool mis) {
  sampler.seek(bounce_dim + dims::kLightPoint);
  return sample_direct_light(scene, hit, sh, wo, sampler.next_2d(), mis);
}

/// Next-event estimation at a non-delta hit: sample_direct_light and its shadow ray.
/// `verdict()` is asked only for light samples that would contribute; Lit / Shadowed replace
/// the shadow ray (counted in rays.shadow_skipped).
template <typename Verdict>
Color direct_light(const Scene& scene, const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                   Sampler& sampler, uint32_t bounce_dim, bool mis, RayCounts& rays,
                   Verdict verdict) {
  auto c = sample_direct_light(scene, hit, sh, wo, sampler, bounce_dim, mis);
  if (!c) return {};
  const Visibility v = verdict();
  if (v == Visibility::Trace) {
    ++rays.shadow;
    if (scene.occluded(c->shadow)) return {};
  } else {
    ++rays.shadow_skipped;
    if (v == Visibility::Shadowed) return {};
  }
  return c->value;
}

inline Color direct_light(const Scene& scene, const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                          Sampler& sampler, uint32_t bounce_dim, bool mis, RayCounts& rays) {
  return direct_light(scene, hit, sh, wo, sampler, bounce_dim, mis, rays,
                      [] { return Visibility::Trace; });
}

/// A BSDF sample with its direction in world space.
struct WorldSample {
  Vec3 wi;
  BsdfSample s;
};

/// A BSDF sample (drawn in sh's local frame, toward wo) as a world direction, when it can
/// carry light: a sample was drawn, its weight is not zero, and it is geometrically
/// consistent with the true surface (geometric_ok). Every sampled continuation goes through
/// here.
inline std::optional<WorldSample> usable_sample(const Shading& sh, Vec3 wo,
                                                const std::optional<BsdfSample>& bs) {
  if (!bs || is_black(bs->weight)) return std::nullopt;
  const Vec3 wi = sh.frame.to_world(bs->wi);
  if (!geometric_ok(wo, wi, sh.ng, bs->transmission)) return std::nullopt;
  return WorldSample{wi, *bs};
}

/// A radiance path's next segment after BSDF sampling at bounce `depth`.
struct Continuation {
  Vec3 wi;     // world-space direction of the next ray
  Color beta;  // path throughput after the bounce (and Russian roulette)
  float pdf;   // the BSDF sample's density (discrete probability for delta lobes)
  bool delta;
  float eta_scale;  // the path's eta_scale after the bounce (see continue_path)
};

/// Continues a path with `bs`, a sample of sh.bsdf toward wo: checks geometric consistency,
/// updates the throughput, and from `rr_depth` on either plays Russian roulette
/// (radiance_roulette, number u_roulette) or, with Termination::Fractional, ends the path once
/// max channel of beta x eta_scale falls below `fractional_threshold` (no compensation:
/// biased). nullopt when the path ends.
///
/// eta_scale is the product of eta^2 over the path's refractions so far (1 at the camera): it
/// undoes the 1 / eta^2 that radiance picks up on entering a denser medium and that it loses
/// again on leaving, so that a path inside glass is not killed for a factor that the exit
/// gives back (as pbrt's etaScale and Mitsuba's eta^2 in their roulette).
inline std::optional<Continuation> continue_path(
    const Shading& sh, Vec3 wo, const std::optional<BsdfSample>& bs, float u_roulette, int depth,
    int rr_depth, Color beta, float eta_scale,
    Termination termination = Termination::RussianRoulette, float fractional_threshold = 0.01f) {
  auto ws = usable_sample(sh, wo, bs);
  if (!ws) return std::nullopt;
  beta *= ws->s.weight;
  if (ws->s.transmission) eta_scale *= ws->s.eta * ws->s.eta;
  if (termination == Termination::Fractional) {
    if (depth + 1 >= rr_depth && !(max_component(beta) * eta_scale >= fractional_threshold))
      return std::nullopt;
  } else if (depth + 1 >= rr_depth) {
    const auto survived = radiance_roulette(beta, eta_scale, [&] { return u_roulette; });
    if (!survived) return std::nullopt;
    beta = *survived;
  }
  return Continuation{ws->wi, beta, ws->s.pdf, ws->s.delta, eta_scale};
}

/// What an eye path carries from one vertex to the next: its throughput and eta^2 product (as
/// continue_path takes them), what emission_weight needs at the next hit (whether the last
/// bounce was ideal specular, its density, the vertex it left), and its run of ideal specular
/// bounces (specular_chain_ends).
struct EyePathState {
  Color beta{1.0f};
  float eta_scale = 1;
  bool prev_delta = true;  // the camera counts as an ideal specular bounce
  float prev_pdf = 0;
  Vec3 prev_p;
  int delta_run = 0;

  /// Takes the bounce `next` (continue_path's) from `hit`: the ray to trace next, or nullopt
  /// when the path ends there (no continuation, or too long a chain of ideal specular bounces).
  std::optional<Ray> advance(const std::optional<Continuation>& next, const SurfaceHit& hit) {
    if (!next || specular_chain_ends(delta_run, next->delta)) return std::nullopt;
    beta = next->beta;
    eta_scale = next->eta_scale;
    prev_delta = next->delta;
    prev_pdf = next->pdf;
    prev_p = hit.p;
    return Scene::spawn(hit, next->wi);
  }
};

/// Whether continue_path at bounce `depth` reads its Russian-roulette number.
inline bool plays_roulette(int depth, int rr_depth, Termination termination) {
  return termination == Termination::RussianRoulette && depth + 1 >= rr_depth;
}

/// continue_path with the BSDF and roulette dimensions of the bounce starting at `dim` (only
/// those the BSDF and the termination read are drawn).
inline std::optional<Continuation> continue_path(
    const Shading& sh, Vec3 wo, Sampler& sampler, uint32_t dim, int depth, int rr_depth, Color beta,
    float eta_scale, Termination termination = Termination::RussianRoulette,
    float fractional_threshold = 0.01f) {
  const auto bs = sh.bsdf.sample(sh.frame.to_local(wo), sampler, dim, Transport::Radiance);
  float u_roulette = 0;
  if (bs && plays_roulette(depth, rr_depth, termination)) {
    sampler.seek(dim + dims::kRoulette);
    u_roulette = sampler.next_1d();
  }
  return continue_path(sh, wo, bs, u_roulette, depth, rr_depth, beta, eta_scale, termination,
                       fractional_threshold);
}

}  // namespace caustic
