// Distribution ray tracing (Cook, Porter and Carpenter 1984) as the course describes it:
// L (S|D)* E down to a fixed depth, "impractical due to a fan-out of N at every level". At
// every non-ideal vertex one light sample (next-event estimation), then N = --branching
// BSDF-sampled child rays, each followed in turn; an ideal specular vertex goes on with one
// ray (reflection or refraction chosen by Fresnel's probabilities). No Russian roulette: the
// tree reaches the depth wherever it can, which costs about N^depth rays per camera sample.
//
// The light sample and the N children that find emission are weighted by the power heuristic
// with sample counts (Veach 1997, section 9.2: (n_i p_i)^2 / sum_j (n_j p_j)^2, n = 1 for the
// light sample and N for the children), so the estimate is unbiased for paths up to the depth:
// it equals path's with the same --max-depth and no roulette (what a test checks).
//
// Dimensions: the tree's nodes are numbered in heap order (the camera ray's hit is node 0, the
// children of node j are N j + 1 .. N j + N; a specular vertex's one child is N j + 1). Node k
// draws, at dims::bounce(k), the BSDF sample of the ray that reaches it (lobe and direction)
// and its own light sample (kLightPoint), as path's bounce k does. Numbers of nodes beyond
// 2^32 / 8 wrap around the dimensions (those renders take years).
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

namespace {

/// A ray of the tree waiting to be traced: its throughput from the camera (children's 1 / N
/// included) and how it was sampled, for the MIS weight of the emission it finds.
struct Branch {
  Ray ray;
  Color beta;
  uint64_t node = 0;
  int depth = 0;
  bool prev_delta = true;  // from the camera or an ideal specular vertex
  float prev_pdf = 0;      // the BSDF sample's density times the parent's children count
  Vec3 prev_p;
  int delta_run = 0;  // ideal specular bounces in a row before it (specular_chain_ends)
};

uint32_t node_dim(uint64_t node) {
  return static_cast<uint32_t>(dims::kFirstBounce + node * dims::kPerBounce);
}

/// Next-event estimation at a non-ideal vertex, weighted against the vertex's `n` children.
Color light_sample(const Scene& scene, const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                   Sampler& sampler, uint32_t dim, uint32_t n, RayCounts& rays) {
  sampler.seek(dim + dims::kLightPoint);
  const auto ls = scene.lights().sample_li(hit.p, sampler.next_2d());
  if (!ls || is_black(ls->li) || !(ls->pdf > 0)) return {};
  const bool transmission = dot(ls->wi, sh.ng) * dot(wo, sh.ng) < 0;
  if (transmission && !sh.bsdf.has_transmission()) return {};
  const Vec3 wo_l = sh.frame.to_local(wo), wi_l = sh.frame.to_local(ls->wi);
  const Color f = sh.bsdf.eval(wo_l, wi_l);
  if (is_black(f)) return {};
  const float w =
      ls->delta ? 1.0f : power_heuristic(ls->pdf, static_cast<float>(n) * sh.bsdf.pdf(wo_l, wi_l));
  const Ray shadow = std::isinf(ls->dist)
                         ? Scene::spawn(hit, ls->wi)
                         : Scene::spawn_to(hit, ls->p_light, ls->n_light, ls->p_light_error);
  ++rays.shadow;
  if (scene.occluded(shadow)) return {};
  return f * ls->li * (w / ls->pdf);
}

/// The children of the vertex of `b` (at `hit`), pushed onto `stack`: N BSDF samples, or one
/// at an ideal specular surface.
void branch(const Shading& sh, Vec3 wo, const SurfaceHit& hit, const Branch& b, uint32_t n,
            Sampler& sampler, std::vector<Branch>& stack) {
  const bool delta = sh.bsdf.is_delta();
  const uint32_t children = delta ? 1 : n;
  const Vec3 wo_l = sh.frame.to_local(wo);
  for (uint32_t c = 0; c < children; ++c) {
    const uint64_t node = b.node * n + 1 + c;
    const auto ws =
        usable_sample(sh, wo, sh.bsdf.sample(wo_l, sampler, node_dim(node), Transport::Radiance));
    if (!ws) continue;
    Branch child;
    child.delta_run = b.delta_run;
    if (specular_chain_ends(child.delta_run, ws->s.delta)) continue;
    child.ray = Scene::spawn(hit, ws->wi);
    child.beta = b.beta * ws->s.weight / static_cast<float>(children);
    child.node = node;
    child.depth = b.depth + 1;
    child.prev_delta = ws->s.delta;
    child.prev_pdf = ws->s.pdf * static_cast<float>(children);
    child.prev_p = hit.p;
    stack.push_back(child);
  }
}

Color distribution_one(const EstimatorContext& ctx, const CameraSample& c, Sampler& sampler,
                       RayCounts& rays, std::vector<Branch>& stack) {
  const Scene& scene = ctx.scene;
  const LightSet& lights = scene.lights();
  const int max_depth = distribution_depth(ctx.options);
  const uint32_t n = ctx.options.distribution.branching;
  Color l;
  stack.clear();
  stack.push_back({c.ray, Color(1.0f), 0, 0, true, 0, {}, 0});
  bool first = true;
  while (!stack.empty()) {
    const Branch b = stack.back();
    stack.pop_back();
    std::optional<SurfaceHit> hit;
    if (first) {
      hit = c.traced ? c.hit : scene.intersect(b.ray);
      first = false;
    } else {
      ++rays.bounce;
      hit = scene.intersect(b.ray);
    }
    const Vec3 wo = -b.ray.d;
    if (!hit) {
      const Color bg = scene.background();
      if (!is_black(bg))
        l += b.beta * bg * emission_weight(Strategy::Mis, b.prev_delta, b.prev_pdf, [&] {
               return lights.pdf_li_environment();
             });
      continue;
    }
    const Color le = scene.emitted(*hit, wo);
    if (!is_black(le))
      l += b.beta * le * emission_weight(Strategy::Mis, b.prev_delta, b.prev_pdf, [&] {
             return lights.pdf_li_area(b.prev_p, hit->prim, hit->p, hit->ng);
           });
    if (b.depth >= max_depth) continue;
    const Shading sh = shade(scene, *hit, wo);
    if (!sh.bsdf.is_delta())
      l += b.beta * light_sample(scene, *hit, sh, wo, sampler, node_dim(b.node), n, rays);
    branch(sh, wo, *hit, b, n, sampler, stack);
  }
  return l;
}

}  // namespace

int distribution_depth(const RenderOptions& options) {
  return options.max_depth >= kMaxPathDepth ? options.distribution.max_depth : options.max_depth;
}

double distribution_rays_per_sample(uint32_t branching, int depth) {
  const double n = branching;
  if (branching == 1) return 1 + 2.0 * depth;
  const double nd = std::pow(n, depth);
  return std::isfinite(nd) ? 1 + (1 + n) * (nd - 1) / (n - 1) : INFINITY;
}

void check_distribution_cost(const RenderOptions& o, int width, int height) {
  if (o.distribution.force) return;
  const int depth = distribution_depth(o);
  const double per_sample = distribution_rays_per_sample(o.distribution.branching, depth);
  const double spp = o.time_budget > 0 ? 1.0 : static_cast<double>(o.spp);
  const double rays = per_sample * spp * width * height;
  if (!(rays > kDistributionForceRays)) return;
  char text[400];
  std::snprintf(text, sizeof text,
                "distribution: --branching %u to depth %d traces up to %.3g rays (%.3g per camera "
                "sample, %.0f samples per pixel at %d x %d), more than %.0e (hours at 10 M "
                "rays/s); lower --max-depth, --branching or --spp, or pass --force",
                o.distribution.branching, depth, rays, per_sample, spp, width, height,
                kDistributionForceRays);
  throw std::invalid_argument(text);
}

void distribution_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
                     RayCounts& rays) {
  thread_local std::vector<Branch> stack;
  each_sample(samples, sampler, [&](const CameraSample& c) {
    return distribution_one(ctx, c, sampler, rays, stack);
  });
}

}  // namespace caustic
