#include "passes/final_gather.h"

#include <algorithm>
#include <initializer_list>
#include <vector>

#include "passes/lightmap.h"

namespace caustic {

namespace {
constexpr int kMaxChain = 64;  // ideal specular bounces of a gather ray before it is dropped
}  // namespace

PhotonQuery& thread_query() {
  static thread_local PhotonQuery q;
  return q;
}

Color visible_estimate(const Scene& scene, const PhotonMap& map, const SurfaceHit& hit,
                       const Shading& sh, Vec3 wo, const EstimateOptions& est, RayCounts& rays) {
  PhotonQuery& q = thread_query();
  const std::span<const Neighbor> nearest = q.knn(map, hit.p, 1, est.max_radius);
  if (nearest.empty()) return {};
  const Photon& p = map[nearest[0].index];
  Vec3 n = p.surface_normal();
  if (dot(n, p.incoming()) < 0) n = -n;
  if (!photon_visible(scene, hit, sh.frame.n, p.position, n, rays)) return {};
  return radiance_estimate(map, q, hit.p, sh.frame.n, wo, sh.bsdf, sh.frame, est);
}

bool photon_visible(const Scene& scene, const SurfaceHit& x, Vec3 nx, Vec3 p, Vec3 n,
                    RayCounts& rays) {
  // Both ends are lifted off their surfaces, along the normals on the side the light is on,
  // by 1e-3 of their distance (at least their floating-point error bounds): a query point and
  // a photon on one plane (the common case) would otherwise be joined by a segment that runs
  // along the plane within its rounding error and hits it.
  const float dist = length(p - x.p);
  if (!(dist > 0)) return true;  // the same point
  const float err_x = max_component(x.p_error) + max_component(vabs(x.p)) * 0x1p-21f;
  const float err_p = max_component(vabs(p)) * 0x1p-21f;
  const float lift = std::max({1e-3f * dist, 4 * err_x, 4 * err_p});
  const Vec3 a = x.p + nx * lift, b = p + n * lift;
  const Vec3 d = b - a;
  const float len = length(d);
  if (!(len > 0)) return true;
  // The segment runs to b itself: b is already off the photon's surface, and a photon can lie
  // closer to a wall than any fraction of the segment one might shorten it by (hard/sealed-box:
  // photons 8e-6 m inside a wall, 0.19 m from the point outside; a segment shortened by 1e-4 of
  // its length stopped 1.9e-5 m short of the wall and let their light out).
  ++rays.gather;
  return !scene.occluded(Ray{a, d / len, len});
}

Color FinalGather::global_radiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                                   RayCounts& rays) const {
  if (sh.bsdf.kind == MaterialKind::Lambertian) {
    if (is_black(sh.bsdf.color)) return {};
    if (po_.gather_source == GatherSource::Lightmap && maps_.lightmaps)
      return lightmap_radiance(*maps_.lightmaps, hit, sh, wo, LightmapLayer::Full)
          .value_or(Color());
    // No radiance photon whose estimate covers y: no photon arrives near y at the local
    // density's scale (behind a wall, in a closed-off room): zero, not a wider search.
    const PhotonMap& rp = maps_.radiance.map();
    std::optional<Color> e = maps_.radiance.lookup_visible(hit.p, sh.frame.n, [&](uint32_t i) {
      return photon_visible(scene_, hit, sh.frame.n, rp[i].position, rp[i].surface_normal(), rays);
    });
    return e ? sh.bsdf.color * kInvPi * *e : Color();
  }
  return visible_estimate(scene_, maps_.global, hit, sh, wo, maps_.global_est, rays);
}

FinalGather::Hit FinalGather::trace(const SurfaceHit& from, Vec3 wi, Pcg32& rng,
                                    RayCounts& rays) const {
  Hit out;
  Ray ray = Scene::spawn(from, wi);
  Color beta(1.0f);
  float eta_scale = 1;  // product of eta^2 over the refractions (continue_path)
  const int limit = std::min(max_depth_, kMaxChain);
  for (int depth = 0;; ++depth) {
    ++rays.gather;
    auto hit = scene_.intersect(ray);
    if (!hit) return out;
    if (depth == 0) out.distance = hit->t;
    Vec3 wo = -ray.d;
    Shading sh = shade(scene_, *hit, wo);
    if (!sh.bsdf.is_delta()) {
      out.radiance = beta * global_radiance(*hit, sh, wo, rays);
      return out;
    }
    if (depth + 1 >= limit) return out;
    float u_lobe = rng.next_float();
    Vec2 u = rng.next_2d();
    auto ws = usable_sample(sh, wo,
                            sh.bsdf.sample(sh.frame.to_local(wo), u_lobe, u, Transport::Radiance));
    if (!ws) return out;
    const Vec3 d = ws->wi;
    beta *= ws->s.weight;
    if (ws->s.transmission) eta_scale *= ws->s.eta * ws->s.eta;
    if (depth + 1 >= rr_depth_) {
      const auto survived = radiance_roulette(beta, eta_scale, [&] { return rng.next_float(); });
      if (!survived) return out;
      beta = *survived;
    }
    ray = Scene::spawn(*hit, d);
  }
}

HemisphereGather FinalGather::hemisphere(const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                                         Pcg32& rng, RayCounts& rays) const {
  HemisphereGather g;
  g.m = static_cast<int>(po_.gather_theta);
  g.n = static_cast<int>(po_.gather_phi);
  const size_t count = static_cast<size_t>(g.m) * g.n;
  std::vector<Vec2> jitter(count);
  for (Vec2& j : jitter) j = rng.next_2d();
  g.local_dirs = stratified_gather_directions(g.m, g.n, jitter);
  g.radiance.assign(count, Color());
  g.distance.assign(count, kInf);
  for (size_t i = 0; i < count; ++i) {
    Vec3 wi = sh.frame.to_world(g.local_dirs[i]);
    if (!geometric_ok(wo, wi, sh.ng, false)) continue;
    Hit h = trace(hit, wi, rng, rays);
    g.radiance[i] = h.radiance;
    g.distance[i] = h.distance;
  }
  return g;
}

Color FinalGather::irradiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                              RayCounts& rays) const {
  HemisphereGather g = hemisphere(hit, sh, wo, rng, rays);
  Color sum;
  for (const Color& l : g.radiance) sum += l;
  return sum * (kPi / static_cast<float>(g.radiance.size()));
}

Color FinalGather::glossy(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                          RayCounts& rays) const {
  const uint32_t m = po_.gather_theta, n = po_.gather_phi;
  Vec3 wo_l = sh.frame.to_local(wo);
  Color sum;
  for (uint32_t j = 0; j < m; ++j)
    for (uint32_t k = 0; k < n; ++k) {
      float u_lobe = rng.next_float();
      Vec2 r = rng.next_2d();
      Vec2 u{(j + r.x) / m, (k + r.y) / n};
      auto ws = usable_sample(sh, wo, sh.bsdf.sample(wo_l, u_lobe, u, Transport::Radiance));
      if (!ws) continue;
      sum += ws->s.weight * trace(hit, ws->wi, rng, rays).radiance;
    }
  return sum / static_cast<float>(m * n);
}

}  // namespace caustic
