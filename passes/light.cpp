// Light tracing: L (S|D)* E from the lights. Each light path is connected to the camera at
// its emission point (area lights seen directly) and at every non-delta surface vertex, and
// the contribution is splatted into the pixel it projects to. Paths that can reach the
// camera only through ideal specular chains (L ... S+ E: caustics seen in a mirror, the
// emitter seen through glass) have zero probability here; they are the path tracer's job.
//
// Importance transport: refraction is not scaled by 1/eta^2, and shading normals get the
// adjoint correction |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|) (Veach 1997, section 5.3).
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {

namespace {

/// Connects a surface vertex to the camera; returns the splat if visible and non-zero.
void connect_surface(const Scene& scene, const PerspectiveCamera& camera, const SurfaceHit& hit,
                     const Shading& sh, Vec3 wo, Color beta, RayCounts& rays,
                     std::vector<Splat>& out) {
  auto c = camera.connect(hit.p);
  if (!c) return;
  if (!geometric_ok(wo, c->wi, sh.ng, dot(wo, sh.ng) * dot(c->wi, sh.ng) < 0)) return;
  Color f = sh.bsdf.eval(sh.frame.to_local(wo), sh.frame.to_local(c->wi));
  if (is_black(f)) return;
  f *= shading_correction(wo, c->wi, sh.ng, sh.frame.n);
  ++rays.shadow;
  if (scene.occluded(Scene::spawn_to(hit, camera.position()))) return;
  Color v = beta * f * c->importance;
  int x = static_cast<int>(c->raster.x), y = static_cast<int>(c->raster.y);
  out.push_back({static_cast<uint32_t>(y * camera.width() + x), v});
}

}  // namespace

void light_trace(const EstimatorContext& ctx, const PerspectiveCamera& camera, Sampler& sampler,
                 RayCounts& rays, std::vector<Splat>& out) {
  const Scene& scene = ctx.scene;
  uint32_t dim = dims::bounce(0);
  sampler.seek(dim + dims::kLightChoice);
  float u_choice = sampler.next_1d();
  Vec2 u_pos = sampler.next_2d();
  sampler.seek(dim + dims::kBsdfDir);
  Vec2 u_dir = sampler.next_2d();
  auto e = scene.lights().sample_le(u_choice, u_pos, u_dir);
  if (!e || is_black(e->weight)) return;

  // The emitter seen directly (area lights only; delta lights are invisible to a pinhole).
  const Light& light = scene.lights().lights()[e->light];
  if (light.kind == LightKind::Area) {
    if (auto c = camera.connect(e->ray.o)) {
      float cos_l = dot(e->n, c->wi);
      if (cos_l > 0) {
        ++rays.shadow;
        Ray r{e->ray.o, c->wi, c->dist * (1 - 1e-4f)};
        if (!scene.occluded(r)) {
          Color v = e->le * (cos_l * c->importance / e->pdf_pos);
          int x = static_cast<int>(c->raster.x), y = static_cast<int>(c->raster.y);
          out.push_back({static_cast<uint32_t>(y * camera.width() + x), v});
        }
      }
    }
  }

  Color beta = e->weight;
  Ray ray = e->ray;
  int delta_run = 0;  // ideal specular bounces in a row (specular_chain_ends)
  for (int depth = 1; depth <= ctx.options.max_depth; ++depth) {
    ++rays.bounce;
    auto hit = scene.intersect(ray);
    if (!hit) break;
    Vec3 wo = -ray.d;
    Shading sh = shade(scene, *hit, wo);
    if (!sh.bsdf.is_delta()) connect_surface(scene, camera, *hit, sh, wo, beta, rays, out);
    if (depth >= ctx.options.max_depth) break;

    dim = dims::bounce(static_cast<uint32_t>(depth));
    auto ws = usable_sample(
        sh, wo, sh.bsdf.sample(sh.frame.to_local(wo), sampler, dim, Transport::Importance));
    if (!ws) break;
    const Vec3 wi = ws->wi;
    const Color w = ws->s.weight * shading_correction(wo, wi, sh.ng, sh.frame.n);
    if (depth >= ctx.options.rr_depth) {  // importance_roulette: the power never grows
      const auto factor = importance_roulette(w, [&] {
        sampler.seek(dim + dims::kRoulette);
        return sampler.next_1d();
      });
      if (!factor) break;
      beta *= *factor;
    } else {
      beta *= w;
    }
    if (specular_chain_ends(delta_run, ws->s.delta)) break;
    ray = Scene::spawn(*hit, wi);
  }
}

}  // namespace caustic
