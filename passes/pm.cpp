// Jensen's two-pass photon mapping. Before the image: the photon maps (photon/shoot.h), their
// kD-trees, radiance photons from the global map, and the irradiance cache's overture. Per
// sample: the eye path is followed through ideal (and near-ideal) specular bounces to its
// first non-specular hit x, where
//   L(x) = Le + L_direct (next-event estimation, shadow map) + L_caustic (caustic map)
//        + L_indirect (final gather onto the global map, or the global map itself for pm-direct).
// The decomposition, the glossy rule, the shadow-map rule and the cache's determinism are in
// docs/pm.md.
#include "passes/pm.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/rng.h"
#include "passes/irradiance_cache.h"
#include "passes/lightmap.h"
#include "passes/shading.h"
#include "photon/density.h"
#include "photon/photon_map.h"
#include "photon/shadow_vote.h"
#include "photon/shoot.h"

namespace caustic {

std::pair<uint32_t, uint32_t> parse_gather_rays(std::string_view text) {
  const std::string v(text);
  auto fail = [&] {
    throw std::invalid_argument("expected N or MxN with 1 <= M x N <= 65536, got '" + v + "'");
  };
  auto number = [&](const std::string& t) -> uint64_t {
    if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) fail();
    return std::stoull(t);
  };
  const size_t x = v.find('x');
  uint64_t m = 1, n = 1;
  if (x == std::string::npos) {
    const uint64_t total = number(v);
    if (total < 1 || total > 65536) fail();
    const double ideal = std::sqrt(total / kPi);
    for (uint64_t d = 1; d <= total; ++d)
      if (total % d == 0 && std::fabs(d - ideal) < std::fabs(m - ideal)) m = d;
    n = total / m;
  } else {
    m = number(v.substr(0, x));
    n = number(v.substr(x + 1));
    if (m < 1 || n < 1 || m * n > 65536) fail();
  }
  return {static_cast<uint32_t>(m), static_cast<uint32_t>(n)};
}

void PhotonMappingOptions::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument(what); };
  if (global_photons < 1 || global_photons > kMaxPhotonTarget) fail("photons must be in 1..2^31");
  if (caustic_photons > kMaxPhotonTarget) fail("caustic photons must be in 0..2^31");
  if (shadow_photons > kMaxPhotonTarget) fail("shadow photons must be in 0..2^31");
  if (k < 1 || k > 100000) fail("k must be in 1..100000");
  if (caustic_k < 1 || caustic_k > 100000) fail("caustic k must be in 1..100000");
  if (shadow_k < 1 || shadow_k > 64) fail("shadow k must be in 1..64");
  if (!(max_radius >= 0) || !std::isfinite(max_radius))
    fail("max radius must be finite and >= 0 (0 = from the scene)");
  if (filter != Filter::Box && filter != Filter::Cone && filter != Filter::Gaussian)
    fail("unknown filter");
  if (!(flatten >= 1) || !std::isfinite(flatten)) fail("flatten must be >= 1");
  if (!(radiance_photon_fraction > 0 && radiance_photon_fraction <= 1))
    fail("radiance photon fraction must be in (0, 1]");
  if (gather_theta < 1 || gather_phi < 1 || uint64_t(gather_theta) * gather_phi > 65536)
    fail("gather rays must be 1..65536 (M x N strata)");
  if (!(cache_accuracy > 0 && cache_accuracy <= 10)) fail("cache accuracy must be in (0, 10]");
  if (!(cache_min_pixels > 0) || !std::isfinite(cache_min_pixels))
    fail("cache min pixels must be > 0");
  if (!(cache_max_pixels >= cache_min_pixels) || !std::isfinite(cache_max_pixels))
    fail("cache max pixels must be finite and >= cache min pixels");
  if (cache_finest_stride < 1 || cache_coarsest_stride < cache_finest_stride ||
      cache_coarsest_stride > 4096)
    fail("cache strides must satisfy 1 <= finest <= coarsest <= 4096");
  if (!(glossy_roughness >= 0 && glossy_roughness <= 1))
    fail("glossy roughness threshold must be in [0, 1]");
  if (gather_source != GatherSource::Photons && gather_source != GatherSource::Lightmap)
    fail("unknown gather source");
  lightmap.validate();
}

namespace {

constexpr int kMaxChain = 64;  // ideal specular bounces of a gather ray before it is dropped

/// Per-thread query buffers (no allocation once warm).
PhotonQuery& thread_query() {
  static thread_local PhotonQuery q;
  return q;
}

/// The nearest photon whose stored normal faces n (dot >= threshold) and whose disc (squared
/// radius `radius2[index]`) contains the query point.
class NearestCovering final : public PhotonCollector {
 public:
  NearestCovering(const PhotonMap& map, const std::vector<float>& radius2, Vec3 n, float threshold,
                  float max2)
      : map_(map), radius2_(radius2), n_(n), threshold_(threshold) {
    worst2 = std::nextafter(max2, kInf);
  }
  void add(uint32_t i, float d2) override {
    if (!(d2 <= radius2_[i])) return;
    if (!(dot(map_[i].surface_normal(), n_) >= threshold_)) return;
    best = i;
    worst2 = d2;  // the tree reports only photons closer than worst2
  }
  std::optional<uint32_t> best;

 private:
  const PhotonMap& map_;
  const std::vector<float>& radius2_;
  Vec3 n_;
  float threshold_;
};

/// Radiance photons (Christensen 1999), as photon/density.h's RadiancePhotons (the same
/// even stride of the global map's Morton order, the same estimate: box filter, k nearest)
/// plus the radius of each one's estimate: a lookup takes the nearest facing radiance photon
/// whose estimate's disc contains the point. Where no photon arrives (behind a wall) the
/// nearest radiance photon can be one across the wall up to max_radius away; its own disc,
/// set by the photons around it, is far smaller, which cuts such light leaks.
struct RadianceMap {
  PhotonMap map;               // positions and side normals (power unused)
  std::vector<Color> e;        // irradiance, W/m^2, by map index
  std::vector<float> radius2;  // squared radius of the estimate, by map index

  static RadianceMap build(const PhotonMap& global, float fraction, const EstimateOptions& est) {
    RadianceMap rm;
    std::vector<Photon> chosen;
    const double f = fraction;
    for (size_t i = 0; i < global.size(); ++i)
      if (std::floor((i + 1) * f) > std::floor(i * f)) {
        Photon p = global[i];
        Vec3 n = p.surface_normal();
        if (dot(n, p.incoming()) < 0) n = -n;
        p.set_normal(n);
        chosen.push_back(p);
      }
    rm.map = PhotonMap(std::move(chosen));
    rm.e.assign(rm.map.size(), Color());
    rm.radius2.assign(rm.map.size(), 0.0f);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, rm.map.size(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                        PhotonQuery& q = thread_query();
                        for (size_t j = r.begin(); j != r.end(); ++j) {
                          const Photon& p = rm.map[j];
                          GatherResult g =
                              gather_photons(global, q, p.position, p.surface_normal(), est);
                          Color sum;
                          for (const Neighbor& nb : g.photons)
                            sum += global[nb.index].power * filter_weight(est, nb.dist2, g.radius2);
                          Color e = sum * (1.0f / (kPi * g.radius2));
                          rm.e[j] = is_finite(e) ? e : Color();
                          rm.radius2[j] = g.radius2;
                        }
                      });
    return rm;
  }

  /// Irradiance of the nearest facing radiance photon whose estimate's disc holds x.
  std::optional<Color> lookup(Vec3 x, Vec3 n, float threshold, float max_radius) const {
    if (map.empty()) return std::nullopt;
    NearestCovering c(map, radius2, n, threshold, max_radius * max_radius);
    PhotonQuery::search(map, x, c);
    if (!c.best) return std::nullopt;
    return e[*c.best];
  }
};

uint64_t sample_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  return hash_combine(hash_combine(hash_combine(seed, a), b), c);
}

}  // namespace

struct PhotonMapping::Impl {
  const Scene& scene;
  const PerspectiveCamera& camera;
  RenderOptions options;
  PhotonMappingOptions po;
  bool direct_only = false;
  PhotonMap global, caustic, shadow;
  RadianceMap radiance;
  EstimateOptions global_est, caustic_est, radiance_est;
  std::optional<IrradianceCache> cache;
  std::optional<Lightmaps> lightmaps;  // baked when wants_lightmaps() (docs/lightmaps.md)
  bool lightmap_method = false;        // --method lightmap: indirect light from the lightmaps
  float pixel_angle = 0;   // world size of a pixel per metre of distance from the camera
  float glossy_alpha = 0;  // GGX alpha below which a glossy surface is followed like S
  float max_radius = 0;
  uint64_t overture_rays = 0;

  Impl(const Scene& s, const PerspectiveCamera& c, const RenderOptions& o)
      : scene(s), camera(c), options(o), po(o.pm) {}

  bool near_specular(const Bsdf& b) const {
    return b.kind == MaterialKind::Glossy && b.alpha < glossy_alpha;
  }

  // ---- visibility --------------------------------------------------------------------------
  Visibility shadow_verdict(Vec3 p, Vec3 n) const {
    switch (shadow_vote(shadow, p, n, po.shadow_k, max_radius)) {
      case ShadowVote::Lit:
        return Visibility::Lit;
      case ShadowVote::Shadowed:
        return Visibility::Shadowed;
      default:
        return Visibility::Trace;
    }
  }

  /// Next-event estimation (passes/shading.h) with the shadow map's verdict replacing the
  /// shadow ray where it is unanimous.
  Color nee(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Sampler& sampler, uint32_t dim,
            bool mis, bool use_map, RayCounts& rays) const {
    return direct_light(scene, hit, sh, wo, sampler, dim, mis, rays, [&] {
      return use_map ? shadow_verdict(hit.p, sh.frame.n) : Visibility::Trace;
    });
  }

  /// The BSDF-sampling half of MIS direct lighting at a glossy first hit: one BSDF sample
  /// (the bounce's BSDF dimensions); emission it hits directly, power-heuristic weighted.
  Color bsdf_emission(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Sampler& sampler,
                      uint32_t dim, RayCounts& rays) const {
    auto ws = usable_sample(
        sh, wo, sh.bsdf.sample(sh.frame.to_local(wo), sampler, dim, Transport::Radiance));
    if (!ws || ws->s.delta) return {};
    const Vec3 wi = ws->wi;
    const BsdfSample& bs = ws->s;
    ++rays.bounce;
    auto h = scene.intersect(Scene::spawn(hit, wi));
    const LightSet& lights = scene.lights();
    if (!h) {
      Color bg = scene.background();
      if (is_black(bg)) return {};
      return bs.weight * bg * power_heuristic(bs.pdf, lights.pdf_li_environment());
    }
    Color le = scene.emitted(*h, -wi);
    if (is_black(le)) return {};
    return bs.weight * le *
           power_heuristic(bs.pdf, lights.pdf_li_area(hit.p, h->prim, h->p, h->ng));
  }

  // ---- photon-map lookups ------------------------------------------------------------------
  /// Outgoing reflected radiance at a gather ray's non-specular end y toward wo, from the
  /// global map (direct photons included: at y the map must give everything). Lambertian:
  /// albedo / pi x the nearest radiance photon's irradiance; glossy: a radiance estimate.
  Color global_radiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo) const {
    PhotonQuery& q = thread_query();
    if (sh.bsdf.kind == MaterialKind::Lambertian) {
      if (is_black(sh.bsdf.color)) return {};
      if (po.gather_source == GatherSource::Lightmap && lightmaps)
        return lightmap_radiance(*lightmaps, hit, sh, wo, LightmapLayer::Full).value_or(Color());
      // No radiance photon whose estimate covers y: no photon arrives near y at the local
      // density's scale (behind a wall, in a closed-off room): zero, not a wider search.
      std::optional<Color> e =
          radiance.lookup(hit.p, sh.frame.n, radiance_est.normal_threshold, max_radius);
      return e ? sh.bsdf.color * kInvPi * *e : Color();
    }
    return radiance_estimate(global, q, hit.p, sh.frame.n, wo, sh.bsdf, sh.frame, global_est);
  }

  /// pm-direct: the global map's estimate at the first hit without its direct photons (next-
  /// event estimation has them) and without its caustic photons (the caustic map has them):
  /// the k nearest non-direct photons fix the radius; the caustic ones among them are skipped.
  Color global_indirect_only(const SurfaceHit& hit, const Shading& sh, Vec3 wo) const {
    EstimateOptions o = global_est;
    o.exclude_direct = true;
    GatherResult g = gather_photons(global, thread_query(), hit.p, sh.frame.n, o);
    if (g.photons.empty()) return {};
    Vec3 wo_l = sh.frame.to_local(wo);
    Color sum;
    for (const Neighbor& nb : g.photons) {
      const Photon& p = global[nb.index];
      if (p.flags & photon_flags::kCaustic) continue;
      Vec3 wi_l = sh.frame.to_local(p.incoming());
      Color f = sh.bsdf.eval(wo_l, wi_l) / std::max(std::fabs(wi_l.z), kMinCos);
      sum += f * p.power * filter_weight(o, nb.dist2, g.radius2);
    }
    Color l = sum * (1.0f / (kPi * g.radius2));
    return is_finite(l) ? l : Color();
  }

  Color caustic_radiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo) const {
    if (caustic.empty()) return {};
    return radiance_estimate(caustic, thread_query(), hit.p, sh.frame.n, wo, sh.bsdf, sh.frame,
                             caustic_est);
  }

  // ---- final gather ------------------------------------------------------------------------
  struct GatherHit {
    Color radiance;
    float distance = kInf;  // to the first surface hit (kInf: the ray left the scene)
  };

  /// A gather ray from x along wi: through ideal specular surfaces (sampling the delta BSDF,
  /// Russian roulette after rr_depth bounces) to a non-specular surface y, where the global
  /// map gives the radiance. Emission and the background are not counted: light reaching x
  /// straight from an emitter is next-event estimation's, and through ideal specular
  /// surfaces only the caustic map's.
  GatherHit trace_gather(const SurfaceHit& from, Vec3 wi, Pcg32& rng, RayCounts& rays) const {
    GatherHit out;
    Ray ray = Scene::spawn(from, wi);
    Color beta(1.0f);
    const int limit = std::min(options.max_depth, kMaxChain);
    for (int depth = 0;; ++depth) {
      ++rays.gather;
      auto hit = scene.intersect(ray);
      if (!hit) return out;
      if (depth == 0) out.distance = hit->t;
      Vec3 wo = -ray.d;
      Shading sh = shade(scene, *hit, wo);
      if (!sh.bsdf.is_delta()) {
        out.radiance = beta * global_radiance(*hit, sh, wo);
        return out;
      }
      if (depth + 1 >= limit) return out;
      float u_lobe = rng.next_float();
      Vec2 u = rng.next_2d();
      auto ws = usable_sample(
          sh, wo, sh.bsdf.sample(sh.frame.to_local(wo), u_lobe, u, Transport::Radiance));
      if (!ws) return out;
      const Vec3 d = ws->wi;
      beta *= ws->s.weight;
      if (depth + 1 >= options.rr_depth) {
        float q = std::min(max_component(beta), 0.95f);
        if (!(q > 0) || rng.next_float() >= q) return out;
        beta /= q;
      }
      ray = Scene::spawn(*hit, d);
    }
  }

  /// Cosine-stratified M x N gather at a Lambertian point: per-stratum radiance and distance.
  HemisphereGather hemisphere_gather(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                                     RayCounts& rays) const {
    HemisphereGather g;
    g.m = static_cast<int>(po.gather_theta);
    g.n = static_cast<int>(po.gather_phi);
    const size_t count = static_cast<size_t>(g.m) * g.n;
    std::vector<Vec2> jitter(count);
    for (Vec2& j : jitter) j = rng.next_2d();
    g.local_dirs = stratified_gather_directions(g.m, g.n, jitter);
    g.radiance.assign(count, Color());
    g.distance.assign(count, kInf);
    for (size_t i = 0; i < count; ++i) {
      Vec3 wi = sh.frame.to_world(g.local_dirs[i]);
      if (!geometric_ok(wo, wi, sh.ng, false)) continue;
      GatherHit h = trace_gather(hit, wi, rng, rays);
      g.radiance[i] = h.radiance;
      g.distance[i] = h.distance;
    }
    return g;
  }

  /// Indirect irradiance E at a Lambertian point by a brute-force (uncached) final gather.
  Color gathered_irradiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                            RayCounts& rays) const {
    HemisphereGather g = hemisphere_gather(hit, sh, wo, rng, rays);
    Color sum;
    for (const Color& l : g.radiance) sum += l;
    return sum * (kPi / static_cast<float>(g.radiance.size()));
  }

  /// Indirect radiance at a rough glossy point: a final gather by BSDF sampling (M x N
  /// strata of the BSDF's 2D sample), not cached.
  Color glossy_gather(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Pcg32& rng,
                      RayCounts& rays) const {
    const uint32_t m = po.gather_theta, n = po.gather_phi;
    Vec3 wo_l = sh.frame.to_local(wo);
    Color sum;
    for (uint32_t j = 0; j < m; ++j)
      for (uint32_t k = 0; k < n; ++k) {
        float u_lobe = rng.next_float();
        Vec2 r = rng.next_2d();
        Vec2 u{(j + r.x) / m, (k + r.y) / n};
        auto ws = usable_sample(sh, wo, sh.bsdf.sample(wo_l, u_lobe, u, Transport::Radiance));
        if (!ws) continue;
        sum += ws->s.weight * trace_gather(hit, ws->wi, rng, rays).radiance;
      }
    return sum / static_cast<float>(m * n);
  }

  // ---- the estimator -----------------------------------------------------------------------
  Color li(Ray ray, const std::optional<SurfaceHit>& camera_hit, Sampler& sampler, RayCounts& rays,
           SampleId id, PmSample& out) const {
    const LightSet& lights = scene.lights();
    Color total, beta(1.0f);
    float eta_scale = 1;  // for Russian roulette (continue_path)
    bool prev_delta = true, via_specular = false;
    float prev_pdf = 0;
    Vec3 prev_p;
    auto add = [&](Color c, Color& component) {
      total += c;
      (via_specular ? out.specular : component) += c;
    };
    for (int depth = 0;; ++depth) {
      auto hit = depth == 0 ? camera_hit : scene.intersect(ray);
      if (!hit) {
        Color bg = scene.background();
        if (!is_black(bg)) {
          float w = prev_delta ? 1.0f : power_heuristic(prev_pdf, lights.pdf_li_environment());
          add(beta * bg * w, out.direct);
        }
        break;
      }
      Vec3 wo = -ray.d;
      Color le = scene.emitted(*hit, wo);
      if (!is_black(le)) {
        float w =
            prev_delta
                ? 1.0f
                : power_heuristic(prev_pdf, lights.pdf_li_area(prev_p, hit->prim, hit->p, hit->ng));
        add(beta * le * w, out.direct);
      }
      if (depth >= options.max_depth) break;
      Shading sh = shade(scene, *hit, wo);
      const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));

      if (!sh.bsdf.is_delta() && !near_specular(sh.bsdf)) {  // the first non-specular hit x
        const bool lambert = sh.bsdf.kind == MaterialKind::Lambertian;
        add(beta * nee(*hit, sh, wo, sampler, dim, !lambert, po.shadow_map, rays), out.direct);
        if (!lambert) add(beta * bsdf_emission(*hit, sh, wo, sampler, dim, rays), out.direct);
        add(beta * caustic_radiance(*hit, sh, wo), out.caustic);
        if (!po.global_map) {
          // No indirect pass: the analysis found no L D D path to the eye (docs/analysis.md).
        } else if (lightmap_method) {  // Lambertian: the lightmap; glossy: pm-direct's estimate
          std::optional<Color> l =
              lightmap_radiance(*lightmaps, *hit, sh, wo, LightmapLayer::Indirect);
          add(beta * (l ? *l : global_indirect_only(*hit, sh, wo)), out.indirect);
        } else if (direct_only) {
          add(beta * global_indirect_only(*hit, sh, wo), out.indirect);
        } else if (lambert) {
          if (!is_black(sh.bsdf.color)) {
            std::optional<Color> e = cache ? cache->interpolate(hit->p, sh.frame.n) : std::nullopt;
            if (e) {
              ++out.interpolated;
            } else {
              Pcg32 rng(sample_seed(options.seed, id.x | (uint64_t(id.y) << 32), id.index,
                                    uint64_t(depth)));
              e = gathered_irradiance(*hit, sh, wo, rng, rays);
              ++out.computed;
            }
            add(beta * sh.bsdf.color * kInvPi * *e, out.indirect);
          }
        } else {
          Pcg32 rng(
              sample_seed(options.seed, id.x | (uint64_t(id.y) << 32), id.index, uint64_t(depth)));
          add(beta * glossy_gather(*hit, sh, wo, rng, rays), out.indirect);
        }
        break;
      }

      // Ideal specular, or glossy below the roughness threshold: continue like path tracing.
      if (!po.specular_recursion) break;
      if (!sh.bsdf.is_delta())
        add(beta * nee(*hit, sh, wo, sampler, dim, true, false, rays), out.direct);
      auto next = continue_path(sh, wo, sampler, dim, depth, options.rr_depth, beta, eta_scale);
      if (!next) break;
      beta = next->beta;
      eta_scale = next->eta_scale;
      prev_delta = next->delta;
      prev_pdf = next->pdf;
      prev_p = hit->p;
      via_specular = true;
      ray = Scene::spawn(*hit, next->wi);
      ++rays.bounce;
    }
    return total;
  }

  // ---- the irradiance cache's overture -----------------------------------------------------
  struct Candidate {
    uint32_t px = 0, py = 0;
    SurfaceHit hit;
    Shading sh;
    Vec3 wo;
    float footprint = 0;
    bool valid = false;
  };

  /// The first non-specular hit seen through pixel centre (px, py), following the eye path
  /// as li() does (random choices from a generator seeded by the pixel and the grid), if it
  /// is a non-black Lambertian surface.
  Candidate find_candidate(uint32_t px, uint32_t py, Pcg32& rng, RayCounts& rays) const {
    Candidate c;
    c.px = px;
    c.py = py;
    Ray ray = camera.generate({px + 0.5f, py + 0.5f});
    ++rays.camera;
    float travelled = 0;
    for (int depth = 0; depth < std::min(options.max_depth, kMaxChain); ++depth) {
      auto hit = scene.intersect(ray);
      if (!hit) return c;
      travelled += hit->t;
      Vec3 wo = -ray.d;
      Shading sh = shade(scene, *hit, wo);
      if (!sh.bsdf.is_delta() && !near_specular(sh.bsdf)) {
        if (sh.bsdf.kind != MaterialKind::Lambertian || is_black(sh.bsdf.color)) return c;
        c.hit = *hit;
        c.sh = sh;
        c.wo = wo;
        c.footprint = travelled * pixel_angle;
        c.valid = true;
        return c;
      }
      float u_lobe = rng.next_float();
      Vec2 u = rng.next_2d();
      auto ws = usable_sample(
          sh, wo, sh.bsdf.sample(sh.frame.to_local(wo), u_lobe, u, Transport::Radiance));
      if (!ws) return c;
      ray = Scene::spawn(*hit, ws->wi);
      ++rays.bounce;
    }
    return c;
  }

  /// Refinement passes over grids of decreasing pixel stride: records are computed in
  /// parallel for the grid points no record covers yet, then inserted in grid order, so the
  /// cache does not depend on thread count or scheduling.
  void overture(Film* film, Stats& stats) {
    const uint32_t w = static_cast<uint32_t>(camera.width()),
                   h = static_cast<uint32_t>(camera.height());
    std::vector<uint32_t> strides;
    for (int s = po.cache_coarsest_stride; s >= po.cache_finest_stride; s /= 2)
      strides.push_back(static_cast<uint32_t>(s));
    double total_points = 0;
    for (uint32_t s : strides) total_points += double((w + s - 1) / s) * ((h + s - 1) / s);
    Progress progress("cache overture", total_points, options.quiet);
    std::atomic<uint64_t> gather_rays{0}, other_rays{0};
    uint64_t candidates_seen = 0;
    for (uint32_t s : strides) {
      const uint32_t gw = (w + s - 1) / s, gh = (h + s - 1) / s, off = s / 2;
      std::vector<std::optional<CacheRecord>> made(size_t(gw) * gh);
      tbb::parallel_for(
          tbb::blocked_range<size_t>(0, made.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
            RayCounts rays;
            for (size_t i = r.begin(); i != r.end(); ++i) {
              uint32_t px = std::min(uint32_t(i % gw) * s + off, w - 1),
                       py = std::min(uint32_t(i / gw) * s + off, h - 1);
              Pcg32 rng(
                  sample_seed(options.seed ^ 0x6361636865ULL, px | (uint64_t(py) << 32), s, 0));
              Candidate c = find_candidate(px, py, rng, rays);
              if (!c.valid || cache->covered(c.hit.p, c.sh.frame.n)) continue;
              HemisphereGather g = hemisphere_gather(c.hit, c.sh, c.wo, rng, rays);
              CacheOptions co = cache->options();
              made[i] = make_record(c.hit.p, c.sh.frame, g, c.footprint, co);
            }
            gather_rays += rays.gather;
            other_rays += rays.camera + rays.bounce;
            progress.add(static_cast<double>(r.size()));
          });
      std::vector<CacheRecord> records;
      for (size_t i = 0; i < made.size(); ++i) {
        if (!made[i]) continue;
        records.push_back(*made[i]);
        if (film)
          film->add_cache_record(std::min(uint32_t(i % gw) * s + off, w - 1),
                                 std::min(uint32_t(i / gw) * s + off, h - 1));
      }
      candidates_seen += made.size();
      cache->insert(records);
    }
    progress.finish();
    overture_rays = gather_rays.load();
    stats.add("pm.cache.records", static_cast<double>(cache->size()), "records",
              "irradiance cache records");
    stats.add("pm.cache.overture_points", static_cast<double>(candidates_seen), "points",
              "overture grid points visited");
    stats.add("pm.cache.overture_gather_rays", static_cast<double>(overture_rays), "rays",
              "overture gather rays");
    stats.add("pm.cache.overture_eye_rays", static_cast<double>(other_rays.load()), "rays",
              "overture eye rays");
  }
};

PhotonMapping::PhotonMapping(const Scene& scene, const PerspectiveCamera& camera,
                             const RenderOptions& options, Stats& stats, Film* film)
    : impl_(std::make_unique<Impl>(scene, camera, options)) {
  Impl& m = *impl_;
  const PhotonMappingOptions& po = m.po;
  po.validate();
  m.direct_only = options.method == Method::PmDirect;
  m.lightmap_method = options.method == Method::Lightmap;
  if (m.lightmap_method) m.direct_only = true;  // as pm-direct: no radiance photons, no cache
  m.glossy_alpha = po.glossy_roughness * po.glossy_roughness;
  m.pixel_angle = 2 * std::tan(0.5f * camera.camera().yfov) / static_cast<float>(camera.height());
  const float diagonal = length(scene.bounds().extent());
  m.max_radius = po.max_radius > 0
                     ? po.max_radius
                     : 0.05f * (std::isfinite(diagonal) && diagonal > 0 ? diagonal : 1.0f);
  m.global_est.k = po.k;
  m.global_est.max_radius = m.max_radius;
  m.global_est.filter = po.filter;
  m.global_est.flatten = po.flatten;
  m.caustic_est = m.global_est;
  m.caustic_est.k = po.caustic_k;
  // Radiance photons always use the box filter: their estimate is centred on a photon of the
  // map, which it counts at distance 0 (+1/k with the box filter, +w(0)/k = +2.5/k with the
  // cone), while the nearest-radiance-photon lookup favours photons with large Voronoi cells,
  // i.e. low local density (about -0.75/k, measured in the furnace). Box: net +0.25/k.
  m.radiance_est = m.global_est;
  m.radiance_est.filter = Filter::Box;
  m.global_est.validate();
  m.caustic_est.validate();
  const bool use_cache = po.irradiance_cache && po.global_map && !m.direct_only;
  if (use_cache) {
    CacheOptions co;
    co.accuracy = po.cache_accuracy;
    co.min_pixels = po.cache_min_pixels;
    co.max_pixels = po.cache_max_pixels;
    co.validate();
  }

  const bool bake = wants_lightmaps(options.method, po);
  if (bake)
    m.lightmaps =
        prepare_lightmaps(scene.data(), po.lightmap, stats, options.quiet);  // texel areas first
  ShootOptions so;
  so.global_photons = po.global_map ? po.global_photons : 0;
  so.caustic_photons = po.caustic_map ? po.caustic_photons : 0;
  so.shadow_photons = po.shadow_map ? po.shadow_photons : 0;
  so.max_depth = options.max_depth;
  so.sampler = options.sampler;
  so.seed = options.seed;
  so.quiet = options.quiet;
  so.record_hits = bake;
  Timer shoot_timer;
  ShootResult shot = shoot_photons(scene, so);
  stats.add_seconds("pm: photon shooting", shoot_timer.seconds());
  auto map_stats = [&](const char* name, const PhotonSet& set) {
    std::string k = std::string("pm.") + name;
    stats.add(k + ".emitted", static_cast<double>(set.emitted), "photons",
              std::string(name) + " map: photons emitted");
    stats.add(k + ".stored", static_cast<double>(set.photons.size()), "photons",
              std::string(name) + " map: photons stored");
    if (!set.note.empty()) {
      stats.add_text(k + ".note", set.note, std::string(name) + " map: note");
      if (!options.quiet) std::fprintf(stderr, "caustic: note: %s\n", set.note.c_str());
    }
  };
  if (po.global_map) map_stats("global", shot.global);
  if (po.caustic_map) map_stats("caustic", shot.caustic);
  if (po.shadow_map) map_stats("shadow", shot.shadow);

  if (m.lightmaps) bake_lightmaps(*m.lightmaps, shot.global, stats);
  Timer tree_timer;
  {
    Progress progress("kd-trees", 3, options.quiet);
    m.global = PhotonMap(std::move(shot.global.photons));
    progress.add(1);
    m.caustic = PhotonMap(std::move(shot.caustic.photons));
    progress.add(1);
    m.shadow = PhotonMap(std::move(shot.shadow.photons));
    progress.finish();
  }
  stats.add_seconds("pm: kd-tree build", tree_timer.seconds());
  stats.add("pm.max_radius", m.max_radius, "m", "photon search radius limit");

  if (!m.direct_only && po.global_map &&
      po.gather_source != GatherSource::Lightmap) {  // the lightmap replaces them
    Timer rp_timer;
    Progress progress("radiance photons", 1, options.quiet);
    m.radiance = RadianceMap::build(m.global, po.radiance_photon_fraction, m.radiance_est);
    progress.finish();
    stats.add_seconds("pm: radiance photons", rp_timer.seconds());
    stats.add("pm.radiance_photons", static_cast<double>(m.radiance.map.size()), "photons",
              "radiance photons");
  }
  if (use_cache) {
    Timer cache_timer;
    CacheOptions co;
    co.accuracy = po.cache_accuracy;
    co.min_pixels = po.cache_min_pixels;
    co.max_pixels = po.cache_max_pixels;
    m.cache.emplace(scene.bounds(), co);
    m.overture(film, stats);
    stats.add_seconds("pm: cache overture", cache_timer.seconds());
  }
}

PhotonMapping::~PhotonMapping() = default;

Color PhotonMapping::li(Ray ray, const std::optional<SurfaceHit>& hit, Sampler& sampler,
                        RayCounts& rays, SampleId id, PmSample& out) const {
  return impl_->li(ray, hit, sampler, rays, id, out);
}

size_t PhotonMapping::cache_records() const { return impl_->cache ? impl_->cache->size() : 0; }
uint64_t PhotonMapping::overture_gather_rays() const { return impl_->overture_rays; }

void PhotonMapping::add_image_stats(Stats& stats, const RayCounts& rays,
                                    const PmCounters& counters) const {
  stats.add("gather_rays", static_cast<double>(rays.gather), "rays",
            "final-gather rays (image pass)");
  stats.add("shadow_rays_skipped", static_cast<double>(rays.shadow_skipped), "rays",
            "shadow rays skipped (shadow map)");
  if (!impl_->direct_only) {
    const double n = static_cast<double>(counters.interpolated + counters.computed);
    stats.add("pm.cache.interpolated", static_cast<double>(counters.interpolated), "samples",
              "Lambertian first hits interpolated from the cache");
    stats.add("pm.cache.computed", static_cast<double>(counters.computed), "samples",
              "Lambertian first hits final-gathered");
    stats.add("pm.cache.interpolated_fraction", n > 0 ? counters.interpolated / n : 0.0, "",
              "fraction of Lambertian first hits interpolated");
  }
}

}  // namespace caustic
