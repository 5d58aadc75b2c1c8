#include "passes/cache_overture.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>
#include <vector>

#include "core/progress.h"
#include "core/rng.h"

namespace caustic {

namespace {

constexpr int kMaxChain = 64;  // specular bounces of an overture eye path before it gives up

/// A grid point's first non-specular hit, if it is a non-black Lambertian surface.
struct Candidate {
  SurfaceHit hit;
  Shading sh;
  Vec3 wo;
  float footprint = 0;  // world size of a pixel there
  bool valid = false;
};

/// The first non-specular hit seen through pixel centre (px, py), following the eye path as
/// pm's eye paths do (random choices from `rng`).
Candidate find_candidate(const Scene& scene, const PerspectiveCamera& camera, int max_depth,
                         float glossy_alpha, float pixel_angle, uint32_t px, uint32_t py,
                         Pcg32& rng, RayCounts& rays) {
  Candidate c;
  Ray ray = camera.generate({px + 0.5f, py + 0.5f});
  ++rays.camera;
  float travelled = 0;
  for (int depth = 0; depth < std::min(max_depth, kMaxChain); ++depth) {
    auto hit = scene.intersect(ray);
    if (!hit) return c;
    travelled += hit->t;
    Vec3 wo = -ray.d;
    Shading sh = shade(scene, *hit, wo);
    if (!sh.bsdf.is_delta() && !near_specular(sh.bsdf, glossy_alpha)) {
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
    auto ws = usable_sample(sh, wo,
                            sh.bsdf.sample(sh.frame.to_local(wo), u_lobe, u, Transport::Radiance));
    if (!ws) return c;
    ray = Scene::spawn(*hit, ws->wi);
    ++rays.bounce;
  }
  return c;
}

}  // namespace

uint64_t sample_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  return hash_combine(hash_combine(hash_combine(seed, a), b), c);
}

void run_cache_overture(IrradianceCache& cache, const Scene& scene, const PerspectiveCamera& camera,
                        const FinalGather& gather, const RenderOptions& options, float glossy_alpha,
                        Film* film, Stats& stats) {
  const CacheOptions& co = options.pm.cache;
  const float pixel_angle =
      2 * std::tan(0.5f * camera.camera().yfov) / static_cast<float>(camera.height());
  const uint32_t w = static_cast<uint32_t>(camera.width()),
                 h = static_cast<uint32_t>(camera.height());
  std::vector<uint32_t> strides;
  for (int s = co.coarsest_stride; s >= co.finest_stride; s /= 2)
    strides.push_back(static_cast<uint32_t>(s));
  double total_points = 0;
  for (uint32_t s : strides) total_points += double((w + s - 1) / s) * ((h + s - 1) / s);
  Progress progress("cache overture", total_points, options.quiet);
  std::atomic<uint64_t> gather_rays{0}, other_rays{0};
  uint64_t candidates_seen = 0;
  for (uint32_t s : strides) {
    const uint32_t gw = (w + s - 1) / s, gh = (h + s - 1) / s, off = s / 2;
    auto pixel_of = [&](size_t i) {
      return std::pair{std::min(uint32_t(i % gw) * s + off, w - 1),
                       std::min(uint32_t(i / gw) * s + off, h - 1)};
    };
    std::vector<std::optional<CacheRecord>> made(size_t(gw) * gh);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, made.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
          RayCounts rays;
          for (size_t i = r.begin(); i != r.end(); ++i) {
            const auto [px, py] = pixel_of(i);
            Pcg32 rng(sample_seed(options.seed ^ 0x6361636865ULL, px | (uint64_t(py) << 32), s, 0));
            Candidate c = find_candidate(scene, camera, options.max_depth, glossy_alpha,
                                         pixel_angle, px, py, rng, rays);
            if (!c.valid || cache.covered(c.hit.p, c.sh.frame.n)) continue;
            HemisphereGather g = gather.hemisphere(c.hit, c.sh, c.wo, rng, rays);
            made[i] = make_record(c.hit.p, c.sh.frame, g, c.footprint, cache.options());
          }
          gather_rays += rays.gather;
          other_rays += rays.camera + rays.bounce;
          progress.add(static_cast<double>(r.size()));
        });
    std::vector<CacheRecord> records;
    for (size_t i = 0; i < made.size(); ++i) {
      if (!made[i]) continue;
      records.push_back(*made[i]);
      if (film) film->add_cache_record(pixel_of(i).first, pixel_of(i).second);
    }
    candidates_seen += made.size();
    cache.insert(records);
  }
  progress.finish();
  stats.add("pm.cache.records", static_cast<double>(cache.size()), "records",
            "irradiance cache records");
  stats.add("pm.cache.overture_points", static_cast<double>(candidates_seen), "points",
            "overture grid points visited");
  stats.add("pm.cache.overture_gather_rays", static_cast<double>(gather_rays.load()), "rays",
            "overture gather rays");
  stats.add("pm.cache.overture_eye_rays", static_cast<double>(other_rays.load()), "rays",
            "overture eye rays");
}

}  // namespace caustic
