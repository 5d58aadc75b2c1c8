// Path tracing: L (S|D)* E. Next-event estimation and BSDF sampling combined with the power
// heuristic (or either alone: RenderOptions::strategy); Russian roulette after rr_depth bounces
// with survival probability equal to the path throughput's largest channel (capped at 0.95), or
// fractional termination (RenderOptions::termination, biased).
//
// Up to Scene::kPacketSize paths (camera samples) advance together, one vertex per step: each
// live path shades its hit and picks its light sample and its next direction, then the step's
// shadow rays go out as one packet and its bounce rays as another. A path's own arithmetic and
// random numbers are those of tracing it alone (the sampler is restarted at its sample before
// each of its vertices; its values depend only on the sample and the dimension).
#include <array>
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
  constexpr size_t kMax = Scene::kPacketSize;
  if (samples.size() > kMax) throw std::invalid_argument("path_li: at most 8 samples at once");

  struct Path {
    Color beta{1.0f};
    bool alive = true, prev_delta = true;
    float prev_pdf = 0;
    Vec3 prev_p;
    Ray ray;
    std::optional<SurfaceHit> hit;
  };
  std::array<Path, kMax> paths;
  for (size_t k = 0; k < samples.size(); ++k) {
    paths[k].ray = samples[k].ray;
    paths[k].hit = samples[k].hit;
    samples[k].radiance = Color();
  }
  std::array<Ray, kMax> shadow_rays, next_rays;
  std::array<Color, kMax> shadow_values;
  std::array<size_t, kMax> shadow_of, next_of;  // which path each queued ray belongs to
  std::array<std::optional<SurfaceHit>, kMax> next_hits;

  // One step's work, by active path (a live path with a hit below max_depth): its lane, its
  // shading, and the numbers its bounce draws, each dimension drawn for all at once.
  std::array<size_t, kMax> lane;
  std::array<Shading, kMax> sh;
  std::array<SampleId, kMax> ids;
  std::array<BounceNumbers, kMax> u;

  for (int depth = 0;; ++depth) {
    // Emission found by the last step's rays, and the shading of each active path.
    size_t active = 0;
    for (size_t k = 0; k < samples.size(); ++k) {
      Path& p = paths[k];
      if (!p.alive) continue;
      Color& l = samples[k].radiance;
      if (!p.hit) {
        Color bg = scene.background();
        if (!is_black(bg)) {
          float w = p.prev_delta ? 1.0f : bsdf_hit_weight(p.prev_pdf, lights.pdf_li_environment());
          l += p.beta * bg * w;
        }
        p.alive = false;
        continue;
      }
      const SurfaceHit& hit = *p.hit;
      Vec3 wo = -p.ray.d;
      Color le = scene.emitted(hit, wo);
      if (!is_black(le)) {
        float w = p.prev_delta ? 1.0f
                               : bsdf_hit_weight(p.prev_pdf, lights.pdf_li_area(p.prev_p, hit.prim, hit.p, hit.ng));
        l += p.beta * le * w;
      }
      if (depth >= o.max_depth) {
        p.alive = false;
        continue;
      }
      ::new (&sh[active]) Shading(shade(scene, hit, wo));  // in place (see shade)
      ids[active] = samples[k].id;
      lane[active++] = k;
    }
    if (active == 0) break;

    // The step's random numbers, drawn for all active paths at once.
    sampler.batch_bounce(std::span(ids.data(), active), dims::bounce(static_cast<uint32_t>(depth)), u);

    // Light samples, then continuations.
    size_t shadows = 0, nexts = 0;
    for (size_t a = 0; a < active; ++a) {
      const Path& p = paths[lane[a]];
      if (sh[a].bsdf.is_delta() || strategy == Strategy::Bsdf) continue;
      if (auto c = sample_direct_light(scene, *p.hit, sh[a], -p.ray.d, u[a].light_choice, u[a].light_point,
                                       strategy == Strategy::Mis)) {
        shadow_rays[shadows] = c->shadow;
        shadow_values[shadows] = p.beta * c->value;
        shadow_of[shadows++] = lane[a];
      }
    }
    for (size_t a = 0; a < active; ++a) {
      Path& p = paths[lane[a]];
      const Vec3 wo = -p.ray.d;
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
      p.prev_p = p.hit->p;
      next_rays[nexts] = Scene::spawn(*p.hit, next->wi);
      next_of[nexts++] = lane[a];
    }
    if (shadows > 0) {
      rays.shadow += shadows;
      const uint32_t blocked = scene.occluded_packet(std::span(shadow_rays.data(), shadows));
      for (size_t i = 0; i < shadows; ++i)
        if (!(blocked >> i & 1u)) samples[shadow_of[i]].radiance += shadow_values[i];
    }
    if (nexts == 0) break;
    rays.bounce += nexts;
    scene.intersect_packet(std::span(next_rays.data(), nexts), next_hits, /*coherent=*/false);
    for (size_t i = 0; i < nexts; ++i) {
      paths[next_of[i]].ray = next_rays[i];
      paths[next_of[i]].hit = next_hits[i];
    }
  }
}

}  // namespace caustic
