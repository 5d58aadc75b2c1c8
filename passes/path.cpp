// Path tracing: L (S|D)* E. Next-event estimation and BSDF sampling combined with the power
// heuristic (or either alone: RenderOptions::strategy); Russian roulette after rr_depth bounces
// with survival probability equal to the path throughput's largest channel (capped at 0.95), or
// fractional termination (RenderOptions::termination, biased).
//
// Up to Scene::kPacketSize paths (camera samples) advance together, one vertex per step: each
// live path shades its hit, the step's random numbers are drawn for all of them in one batch,
// each path picks its light sample and its next direction, then the step's shadow rays go out
// as one packet and its bounce rays as another. A path's own arithmetic and random numbers are
// those of tracing it alone (a batch gives each sample what start, seek and next_* would: the
// sampler's values depend only on the sample and the dimension).
#include <array>
#include <bit>
#include <new>
#include <stdexcept>

#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

void path_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler, RayCounts& rays) {
  const Scene& scene = ctx.scene;
  const LightSet& lights = scene.lights();
  const RenderOptions& o = ctx.options;
  const Strategy strategy = o.strategy;
  // Weight of emission found by a BSDF-sampled ray whose light-sampling density is pdf_light.
  auto bsdf_hit_weight = [strategy](float pdf_bsdf, float pdf_light) {
    if (strategy == Strategy::Bsdf) return 1.0f;
    if (strategy == Strategy::Light) return 0.0f;
    return power_heuristic(pdf_bsdf, pdf_light);
  };
  // Whether a path at a surface with BSDF b samples a light (next-event estimation).
  auto samples_light = [strategy](const Bsdf& b) { return !b.is_delta() && strategy != Strategy::Bsdf; };
  constexpr size_t kMax = Scene::kPacketSize;
  if (samples.size() > kMax) throw std::invalid_argument("path_li: at most 8 samples at once");

  // Path k lives in lane k of every array: its ray and hit, the shadow ray of its light sample
  // and the bounce ray of its next segment, so that packets are traced in place (masks say
  // which lanes take part) and nothing is copied between steps.
  struct Path {
    Color beta{1.0f};
    bool alive = true, prev_delta = true;
    float prev_pdf = 0;
    Vec3 prev_p;
  };
  const size_t n = samples.size();
  std::array<Path, kMax> paths;
  std::array<Ray, kMax> ray, shadow_ray;
  std::array<std::optional<SurfaceHit>, kMax> hit;
  std::array<Color, kMax> shadow_value;
  for (size_t k = 0; k < n; ++k) {
    ray[k] = samples[k].ray;
    hit[k] = samples[k].hit;
    samples[k].radiance = Color();
  }

  // One step's work, by active path (a live path with a hit below max_depth): its lane, its
  // shading, and the numbers its bounce draws, all drawn at once.
  std::array<size_t, kMax> lane;
  std::array<Shading, kMax> sh;
  std::array<SampleId, kMax> ids;
  std::array<BounceNumbers, kMax> u;

  for (int depth = 0;; ++depth) {
    // Emission found by the last step's rays, and the shading of each active path.
    size_t active = 0;
    uint32_t want = plays_roulette(depth, o.rr_depth, o.termination) ? BounceNumbers::kRoulette : 0u;
    for (size_t k = 0; k < n; ++k) {
      Path& p = paths[k];
      if (!p.alive) continue;
      Color& l = samples[k].radiance;
      if (!hit[k]) {
        Color bg = scene.background();
        if (!is_black(bg)) {
          float w = p.prev_delta ? 1.0f : bsdf_hit_weight(p.prev_pdf, lights.pdf_li_environment());
          l += p.beta * bg * w;
        }
        p.alive = false;
        continue;
      }
      const SurfaceHit& h = *hit[k];
      const Vec3 wo = -ray[k].d;
      Color le = scene.emitted(h, wo);
      if (!is_black(le)) {
        float w = p.prev_delta ? 1.0f : bsdf_hit_weight(p.prev_pdf, lights.pdf_li_area(p.prev_p, h.prim, h.p, h.ng));
        l += p.beta * le * w;
      }
      if (depth >= o.max_depth) {
        p.alive = false;
        continue;
      }
      ::new (&sh[active]) Shading(shade(scene, h, wo));  // in place (see shade)
      const Bsdf& b = sh[active].bsdf;
      if (samples_light(b)) want |= BounceNumbers::kLight;
      if (b.uses_lobe_choice()) want |= BounceNumbers::kLobe;
      if (b.uses_direction()) want |= BounceNumbers::kDir;
      ids[active] = samples[k].id;
      lane[active++] = k;
    }
    if (active == 0) break;

    // The step's random numbers, drawn for all active paths at once: the groups some path reads
    // (a value is a pure function of sample and dimension: drawing one a path ignores changes
    // nothing).
    sampler.batch_bounce(std::span(ids.data(), active), dims::bounce(static_cast<uint32_t>(depth)), u, want);

    // Light samples, then continuations.
    uint32_t shadows = 0, nexts = 0;  // masks of the lanes with a shadow ray / a bounce ray
    for (size_t a = 0; a < active; ++a) {
      const size_t k = lane[a];
      if (!samples_light(sh[a].bsdf)) continue;
      if (auto c = sample_direct_light(scene, *hit[k], sh[a], -ray[k].d, u[a].light_choice, u[a].light_point,
                                       strategy == Strategy::Mis)) {
        shadow_ray[k] = c->shadow;
        shadow_value[k] = paths[k].beta * c->value;
        shadows |= 1u << k;
      }
    }
    for (size_t a = 0; a < active; ++a) {
      const size_t k = lane[a];
      Path& p = paths[k];
      const Vec3 wo = -ray[k].d;
      const auto bs = sh[a].bsdf.sample(sh[a].frame.to_local(wo), u[a].lobe, u[a].dir, Transport::Radiance);
      auto next = continue_path(sh[a], wo, bs, u[a].roulette, depth, o.rr_depth, p.beta, o.termination,
                                o.fractional_threshold);
      if (!next) {
        p.alive = false;
        continue;
      }
      p.beta = next->beta;
      p.prev_delta = next->delta;
      p.prev_pdf = next->pdf;
      p.prev_p = hit[k]->p;
      ray[k] = Scene::spawn(*hit[k], next->wi);
      nexts |= 1u << k;
    }
    if (shadows != 0) {
      rays.shadow += static_cast<uint64_t>(std::popcount(shadows));
      const uint32_t lit = shadows & ~scene.occluded_packet(std::span(shadow_ray.data(), n), shadows);
      for (size_t k = 0; k < n; ++k)
        if (lit >> k & 1u) samples[k].radiance += shadow_value[k];
    }
    if (nexts == 0) break;
    rays.bounce += static_cast<uint64_t>(std::popcount(nexts));
    scene.intersect_packet(std::span(ray.data(), n), hit, /*coherent=*/false, nexts);
  }
}

}  // namespace caustic
