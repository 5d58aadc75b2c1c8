// Jensen's two-pass photon mapping. Before the image: the photon maps (photon/shoot.h), their
// kD-trees, radiance photons from the global map, and the irradiance cache's overture
// (passes/cache_overture.h). Per sample: the eye path is followed through ideal (and
// near-ideal) specular bounces to its first non-specular hit x, where
//   L(x) = Le + L_direct (next-event estimation, shadow map) + L_caustic (caustic map)
//        + L_indirect (final gather onto the global map, passes/final_gather.h, or the
//          global map itself for pm-direct).
// The decomposition, the glossy rule, the shadow-map rule and the cache's determinism are in
// docs/pm.md.
#include "passes/pm.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "core/progress.h"
#include "core/rng.h"
#include "passes/cache_overture.h"
#include "passes/final_gather.h"
#include "passes/irradiance_cache.h"
#include "passes/lightmap.h"
#include "passes/shading.h"
#include "photon/density.h"
#include "photon/photon_map.h"
#include "photon/progressive.h"
#include "photon/shadow_vote.h"
#include "photon/shoot.h"

namespace caustic {

struct PhotonMapping::Impl {
  const Scene& scene;
  const PerspectiveCamera& camera;
  RenderOptions options;
  const PhotonMappingOptions& po;
  bool direct_only = false;      // pm-direct and lightmap: no final gather, no cache
  bool lightmap_method = false;  // --method lightmap: indirect light from the lightmaps
  float glossy_alpha = 0;        // GGX alpha below which a glossy surface is followed like S
  uint64_t pass = 0;             // progressive photon pass (1-based); 0: one-pass pm
  float radiance_fraction = 0;   // share of global photons made radiance photons (this pass)
  PhotonMaps maps;
  FinalGather gather;
  std::optional<IrradianceCache> cache;

  Impl(const Scene& s, const PerspectiveCamera& c, const RenderOptions& o)
      : scene(s),
        camera(c),
        options(o),
        po(options.pm),
        gather(s, maps, options.pm, options.max_depth, options.rr_depth) {}

  // ---- visibility --------------------------------------------------------------------------
  Visibility shadow_verdict(Vec3 p, Vec3 n) const {
    switch (shadow_vote(maps.shadow, p, n, po.shadow_k, maps.max_radius)) {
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
  /// (the bounce's BSDF dimensions); emission it hits directly, weighted by emission_weight.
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
      return bs.weight * bg * emission_weight(Strategy::Mis, false, bs.pdf, [&] {
               return lights.pdf_li_environment();
             });
    }
    Color le = scene.emitted(*h, -wi);
    if (is_black(le)) return {};
    return bs.weight * le * emission_weight(Strategy::Mis, false, bs.pdf, [&] {
             return lights.pdf_li_area(hit.p, h->prim, h->p, h->ng);
           });
  }

  // ---- photon-map lookups at the first non-specular hit -----------------------------------
  /// pm-direct: the global map's estimate at the first hit without its direct photons (next-
  /// event estimation has them) and without its caustic photons (the caustic map has them):
  /// the k nearest non-direct photons fix the radius; the caustic ones among them are skipped.
  Color global_indirect_only(const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                             RayCounts& rays) const {
    EstimateOptions o = maps.global_est;
    o.exclude_direct = true;
    GatherResult g = gather_photons(maps.global, thread_query(), hit.p, sh.frame.n, o);
    if (g.photons.empty()) return {};
    {  // no light leaks: the nearest photon must be visible (final_gather.h, photon_visible)
      const Photon& p = maps.global[g.photons[0].index];
      Vec3 n = p.surface_normal();
      if (dot(n, p.incoming()) < 0) n = -n;
      if (!photon_visible(scene, hit, sh.frame.n, p.position, n, rays)) return {};
    }
    Vec3 wo_l = sh.frame.to_local(wo);
    Color sum;
    for (const Neighbor& nb : g.photons) {
      const Photon& p = maps.global[nb.index];
      if (p.flags & photon_flags::kCaustic) continue;
      Vec3 wi_l = sh.frame.to_local(p.incoming());
      Color f = sh.bsdf.eval(wo_l, wi_l) / std::max(std::fabs(wi_l.z), kMinCos);
      sum += f * p.power * filter_weight(o, nb.dist2, g.radius2);
    }
    Color l = sum * (1.0f / (kPi * g.radius2));
    return is_finite(l) ? l : Color();
  }

  Color caustic_radiance(const SurfaceHit& hit, const Shading& sh, Vec3 wo, RayCounts& rays) const {
    if (maps.caustic.empty()) return {};
    return visible_estimate(scene, maps.caustic, hit, sh, wo, maps.caustic_est, rays);
  }

  /// The indirect term at the first non-specular hit x times the path's throughput beta
  /// (docs/pm.md): the lightmap (method lightmap), the global map read at x (pm-direct), or a
  /// final gather (pm), cached at non-black Lambertian points.
  Color indirect(const SurfaceHit& hit, const Shading& sh, Vec3 wo, Color beta, bool lambert,
                 SampleId id, int depth, RayCounts& rays, PmSample& out) const {
    if (!po.global_map) return {};  // the analysis found no L D D path to the eye
    if (lightmap_method) {          // Lambertian: the lightmap; glossy: pm-direct's estimate
      std::optional<Color> l =
          lightmap_radiance(*maps.lightmaps, hit, sh, wo, LightmapLayer::Indirect);
      return beta * (l ? *l : global_indirect_only(hit, sh, wo, rays));
    }
    if (direct_only) return beta * global_indirect_only(hit, sh, wo, rays);
    Pcg32 rng(sample_seed(options.seed, id.x | (uint64_t(id.y) << 32), id.index, uint64_t(depth)));
    if (!lambert) return beta * gather.glossy(hit, sh, wo, rng, rays);
    if (is_black(sh.bsdf.color)) return {};
    std::optional<Color> e = cache ? cache->interpolate(hit.p, sh.frame.n) : std::nullopt;
    if (e) {
      ++out.interpolated;
    } else {
      e = gather.irradiance(hit, sh, wo, rng, rays);
      ++out.computed;
    }
    return beta * sh.bsdf.color * kInvPi * *e;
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
    int delta_run = 0;  // ideal specular bounces in a row (specular_chain_ends)
    auto add = [&](Color c, Color& component) {
      total += c;
      (via_specular ? out.specular : component) += c;
    };
    for (int depth = 0;; ++depth) {
      auto hit = depth == 0 ? camera_hit : scene.intersect(ray);
      if (!hit) {
        Color bg = scene.background();
        if (!is_black(bg))
          add(beta * bg *
                  emission_weight(Strategy::Mis, prev_delta, prev_pdf,
                                  [&] { return lights.pdf_li_environment(); }),
              out.direct);
        break;
      }
      Vec3 wo = -ray.d;
      Color le = scene.emitted(*hit, wo);
      if (!is_black(le))
        add(beta * le *
                emission_weight(
                    Strategy::Mis, prev_delta, prev_pdf,
                    [&] { return lights.pdf_li_area(prev_p, hit->prim, hit->p, hit->ng); }),
            out.direct);
      if (depth >= options.max_depth) break;
      Shading sh = shade(scene, *hit, wo);
      const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));

      if (!sh.bsdf.is_delta() && !near_specular(sh.bsdf, glossy_alpha)) {  // the first D hit x
        const bool lambert = sh.bsdf.kind == MaterialKind::Lambertian;
        add(beta * nee(*hit, sh, wo, sampler, dim, !lambert, po.shadow_map, rays), out.direct);
        if (!lambert) add(beta * bsdf_emission(*hit, sh, wo, sampler, dim, rays), out.direct);
        add(beta * caustic_radiance(*hit, sh, wo, rays), out.caustic);
        add(indirect(*hit, sh, wo, beta, lambert, id, depth, rays, out), out.indirect);
        break;
      }

      // Ideal specular, or glossy below the roughness threshold: continue like path tracing.
      if (!po.specular_recursion) break;
      if (!sh.bsdf.is_delta())
        add(beta * nee(*hit, sh, wo, sampler, dim, true, false, rays), out.direct);
      auto next = continue_path(sh, wo, sampler, dim, depth, options.rr_depth, beta, eta_scale);
      if (!next || specular_chain_ends(delta_run, next->delta)) break;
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

  // ---- before the image pass ---------------------------------------------------------------
  /// How each map is estimated, from the options and the scene's search radius.
  void set_estimates() {
    maps.max_radius = po.max_radius > 0 ? po.max_radius : default_search_radius(scene.bounds());
    maps.global_est.k = po.k;
    maps.global_est.max_radius = maps.max_radius;
    maps.global_est.filter = po.filter;
    maps.global_est.flatten = po.flatten;
    maps.caustic_est = maps.global_est;
    maps.caustic_est.k = po.caustic_k;
    // Radiance photons always use the box filter: their estimate is centred on a photon of
    // the map, which it counts at distance 0 (+1/k with the box filter, +w(0)/k = +2.5/k
    // with the cone), while the nearest-radiance-photon lookup favours photons with large
    // Voronoi cells, i.e. low local density (about -0.75/k, measured in the furnace). Box: net
    // +0.25/k.
    maps.radiance_est = maps.global_est;
    maps.radiance_est.filter = Filter::Box;
    radiance_fraction = po.radiance_photon_fraction;
    if (pass > 0) {
      // Progressive pm (docs/pm.md): the k-nearest-neighbour radius shrinks by the
      // closed-form schedule because k does (r^2 ~ k / density), and the radius limit with it,
      // so that r -> 0 even once k has reached 1. More photons become radiance photons as k
      // falls, so that their discs (set by k) still cover the surfaces between them.
      const double scale = progressive_radius2_scale(pass, options.alpha);
      const auto shrink = [&](EstimateOptions& e, size_t k) {
        e.k = static_cast<size_t>(std::max(1.0, std::round(static_cast<double>(k) * scale)));
        e.max_radius = static_cast<float>(maps.max_radius * std::sqrt(scale));
      };
      shrink(maps.global_est, po.k);
      shrink(maps.caustic_est, po.caustic_k);
      shrink(maps.radiance_est, po.k);
      radiance_fraction = static_cast<float>(std::min(1.0, po.radiance_photon_fraction / scale));
    }
    maps.global_est.validate();
    maps.caustic_est.validate();
  }

  /// The shooting pass: lightmap atlases (texel areas first), the photons, the lightmaps
  /// baked from the global photons, and the kD-trees.
  void shoot(Stats& stats) {
    const bool bake = wants_lightmaps(options.method, po);
    if (bake && po.loaded_maps)
      throw std::invalid_argument(
          "lightmaps cannot be baked from loaded photon maps (a map file holds no hit records)");
    if (bake) maps.lightmaps = prepare_lightmaps(scene.data(), po.lightmap, stats, options.quiet);
    ShootResult shot = shoot_or_load(bake, stats);
    add_map_stats(shot, stats);
    if (maps.lightmaps) bake_lightmaps(*maps.lightmaps, shot.global, stats);
    build_trees(shot, stats);
    stats.add("pm.max_radius", maps.max_radius, "m", "photon search radius limit");
  }

  /// The maps' photons: shot now, or those of --load-maps (the same photons, in the same
  /// order). Hit records for the lightmaps when `record_hits`.
  ShootResult shoot_or_load(bool record_hits, Stats& stats) const {
    Timer shoot_timer;
    ShootResult shot;
    if (po.loaded_maps) {
      if (po.global_map) shot.global = po.loaded_maps->global;
      if (po.caustic_map) shot.caustic = po.loaded_maps->caustic;
      if (po.shadow_map) shot.shadow = po.loaded_maps->shadow;
      stats.add_seconds("pm: photon maps loaded", shoot_timer.seconds());
      return shot;
    }
    ShootOptions so;
    so.global_photons = po.global_map ? po.global_photons : 0;
    so.caustic_photons = po.caustic_map ? po.caustic_photons : 0;
    so.shadow_photons = po.shadow_map ? po.shadow_photons : 0;
    so.max_depth = options.max_depth;
    so.sampler = options.sampler;
    so.seed = options.seed;
    so.quiet = options.quiet;
    so.record_hits = record_hits;
    shot = shoot_photons(scene, so);
    stats.add_seconds("pm: photon shooting", shoot_timer.seconds());
    return shot;
  }

  /// Each map's emitted and stored counts, and its note (also on stderr unless quiet).
  void add_map_stats(const ShootResult& shot, Stats& stats) const {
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
  }

  /// The three kD-trees, from the shot photons (moved out of `shot`).
  void build_trees(ShootResult& shot, Stats& stats) {
    Timer tree_timer;
    Progress progress("kd-trees", 3, options.quiet);
    maps.global = PhotonMap(std::move(shot.global.photons));
    progress.add(1);
    maps.caustic = PhotonMap(std::move(shot.caustic.photons));
    progress.add(1);
    maps.shadow = PhotonMap(std::move(shot.shadow.photons));
    progress.finish();
    stats.add_seconds("pm: kd-tree build", tree_timer.seconds());
  }

  /// Radiance photons for the final gather's Lambertian ends (pm gathering from photons).
  void build_radiance_photons(Stats& stats) {
    if (direct_only || !po.global_map || po.gather_source == GatherSource::Lightmap) return;
    Timer rp_timer;
    Progress progress("radiance photons", 1, options.quiet);
    maps.radiance = RadiancePhotons::build(maps.global, radiance_fraction, maps.radiance_est);
    progress.finish();
    stats.add_seconds("pm: radiance photons", rp_timer.seconds());
    stats.add("pm.radiance_photons", static_cast<double>(maps.radiance.size()), "photons",
              "radiance photons");
  }

  void build_cache(Film* film, Stats& stats) {
    if (!po.irradiance_cache || !po.global_map || direct_only) return;
    Timer cache_timer;
    cache.emplace(scene.bounds(), po.cache);
    run_cache_overture(*cache, scene, camera, gather, options, glossy_alpha, film, stats);
    stats.add_seconds("pm: cache overture", cache_timer.seconds());
  }
};

PhotonMapping::PhotonMapping(const Scene& scene, const PerspectiveCamera& camera,
                             const RenderOptions& options, Stats& stats, Film* film, uint64_t pass)
    : impl_(std::make_unique<Impl>(scene, camera, options)) {
  Impl& m = *impl_;
  m.pass = pass;
  m.po.validate();
  m.lightmap_method = options.method == Method::Lightmap;
  m.direct_only = options.method == Method::PmDirect || m.lightmap_method;
  m.glossy_alpha = m.po.glossy_roughness * m.po.glossy_roughness;
  m.set_estimates();
  m.shoot(stats);
  m.build_radiance_photons(stats);
  m.build_cache(film, stats);
}

PhotonMapping::~PhotonMapping() = default;

Color PhotonMapping::li(Ray ray, const std::optional<SurfaceHit>& hit, Sampler& sampler,
                        RayCounts& rays, SampleId id, PmSample& out) const {
  return impl_->li(ray, hit, sampler, rays, id, out);
}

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
