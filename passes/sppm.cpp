// Stochastic progressive photon mapping (see passes/sppm.h and docs/pm.md).
//
// Per pass i (1-based):
//  1. eye pass: each pixel's samples (sample indices (i - 1) spp .. i spp - 1) follow S chains
//     (and glossy lobes below the glossy threshold, as pm does) to their first non-specular
//     vertex; emission found on the way and next-event estimation there add to the pixel's
//     direct sum; the vertex, its throughput and its BSDF become a visible point;
//  2. photon pass: shoot_photons (photon/shoot.h) with the pass's seed stores the global map's
//     photons; direct ones (first hits, which next-event estimation counts) are dropped, the
//     rest go into a kD-tree (photon/photon_map.h);
//  3. per pixel: every photon within the pixel's radius R of one of its visible points, on
//     the visible point's front side and on a surface facing the same way, adds
//     beta f_r Phi to the pass's flux; M and the flux, averaged over the pixel's visible
//     points, update (N, tau, R) by progressive_update.
// The pixel's radiance after P passes is direct_sum / (P spp) + tau / (pi R^2 P): each pass's
// photon powers are already divided by the paths it emitted.
#include "passes/sppm.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/progress.h"
#include "passes/final_gather.h"
#include "passes/pass_loop.h"
#include "passes/shading.h"
#include "photon/density.h"
#include "photon/photon_map.h"
#include "photon/progressive.h"
#include "photon/shoot.h"

namespace caustic {

namespace {

/// A photon counts at a visible point only if its surface's normal (turned to the side it
/// arrived from) is within acos(0.9) = 25.8 degrees of the point's: the density estimates'
/// rule (photon/density.h), which keeps light on the far side of a thin wall or around a
/// corner out of the point's disc.
constexpr float kNormalThreshold = 0.9f;

/// The first radius (docs/pm.md, "The first radius"): at least this many pixel widths at the
/// visible points' distance (0.5: the disc spans the pixel's footprint), so that where
/// photons are dense one pass blurs no further than the pixel itself does; and at least the
/// distance of the kFirstPhotons-th nearest photon of the first pass, so that where they are
/// sparse the first estimate has that many photons. Measured on cornell-box and
/// hard/fov-1e-4 (docs/pm.md).
constexpr double kFootprintRadius = 0.5;
constexpr uint32_t kFirstPhotons = 20;

/// A pixel's visible points within this many radii of its first one share its kD-tree query
/// (gather_pixel); measured by bench/bench_sppm (bench/README.md).
constexpr float kShareSlack = 0.5f;

struct VisiblePoint {
  Shading sh;
  SurfaceHit hit;  // for the leak test (photon_visible)
  Vec3 p, wo;
  Color beta;          // throughput from the camera to the point
  float distance = 0;  // eye-path length from the camera to the point (through S chains)
  bool valid = false;
};

struct PixelState {
  ProgressiveStats stats;  // r2 = 0 until the pixel's first visible point (first_radius)
  double r1 = 0;           // the first radius
  double direct[3] = {0, 0, 0};
};

class Sppm {
 public:
  Sppm(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& options)
      : scene_(scene),
        camera_(camera),
        options_(options),
        po_(options.pm),
        spp_(std::max<uint32_t>(options.spp, 1)),
        glossy_alpha_(po_.glossy_roughness * po_.glossy_roughness),
        width_(camera.width()),
        height_(camera.height()),
        pixels_(static_cast<size_t>(width_) * height_),
        points_(pixels_.size() * spp_),
        proto_(make_sampler(options.sampler, options.seed, spp_)),
        samplers_([this] { return proto_->clone(); }) {
    r_bound_ = po_.max_radius > 0 ? po_.max_radius : default_search_radius(scene.bounds());
  }

  /// One pass; returns its photon count (stored, after dropping direct photons).
  uint64_t run_pass(uint64_t pass, Stats& pass_stats) {
    eye_pass(pass);
    ShootOptions so;
    so.global_photons = po_.global_map ? po_.global_photons : 0;
    so.max_depth = options_.max_depth;
    so.sampler = options_.sampler;
    so.seed = progressive_pass_seed(options_.seed, pass);
    so.quiet = true;
    Timer shoot_timer;
    ShootResult shot = shoot_photons(scene_, so);
    shoot_seconds_ += shoot_timer.seconds();
    emitted_ += shot.global.emitted;
    if (pass == 1 && !shot.global.note.empty()) {
      pass_stats.add_text("sppm.note", shot.global.note, "photon pass: note");
      if (!options_.quiet) std::fprintf(stderr, "caustic: note: %s\n", shot.global.note.c_str());
    }
    std::vector<Photon> photons = std::move(shot.global.photons);
    photons.erase(std::remove_if(photons.begin(), photons.end(),
                                 [](const Photon& p) { return p.flags & photon_flags::kDirect; }),
                  photons.end());
    const uint64_t stored = photons.size();
    Timer gather_timer;
    PhotonMap map(std::move(photons));
    bytes_ = std::max<uint64_t>(bytes_, map.size() * sizeof(Photon) + map.index_bytes());
    gather(map);
    gather_seconds_ += gather_timer.seconds();
    return stored;
  }

  /// Adds each pixel's estimate after `passes` passes to the film.
  void develop(Film& film, uint64_t passes) const {
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const PixelState& px = pixels_[static_cast<size_t>(y) * width_ + x];
        const double d = 1.0 / (static_cast<double>(passes) * spp_);
        const double area = kPi * px.stats.r2 * static_cast<double>(passes);
        Color l;
        for (int c = 0; c < 3; ++c)
          l[c] = static_cast<float>(px.direct[c] * d + (area > 0 ? px.stats.tau[c] / area : 0));
        if (!is_finite(l) || min_component(l) < 0) {
          ++nonfinite_;
          l = Color();
        }
        film.add(x, y, l);
      }
  }

  void add_stats(Stats& st, uint64_t passes) const {
    st.add("sppm.passes", static_cast<double>(passes), "passes", "photon passes");
    st.add("sppm.alpha", options_.alpha, "", "progressive alpha");
    double r2 = 0, r1 = 0, with = 0;  // over the pixels that have a radius
    for (const PixelState& px : pixels_) {
      if (!(px.r1 > 0)) continue;
      r2 += px.stats.r2;
      r1 += px.r1 * px.r1;
      ++with;
    }
    const double n = pixels_.empty() ? 1.0 : static_cast<double>(pixels_.size());
    if (with == 0) with = 1;
    st.add("sppm.radius_bound", r_bound_, "m",
           "first radius bound (--max-radius or 5% of diagonal)");
    st.add("sppm.first_radius", std::sqrt(r1 / with), "m",
           "RMS first radius of the pixels with a visible point");
    st.add("sppm.mean_radius", std::sqrt(r2 / with), "m",
           "RMS pixel radius after the last pass (pixels with a visible point)");
    st.add("sppm.footprint_pixels", static_cast<double>(footprint_pixels_.load()) / n, "",
           "share of pixels whose first radius is set by the pixel footprint");
    st.add("sppm.photons_emitted", static_cast<double>(emitted_), "photons",
           "photon paths emitted, all passes");
    st.add("sppm.bytes", static_cast<double>(memory_bytes()), "bytes",
           "visible points, pixel statistics and the largest pass's photon map");
    st.add_seconds("sppm: photon shooting", shoot_seconds_);
    st.add_seconds("sppm: photon gathering", gather_seconds_);
    st.add_seconds("sppm: eye passes", eye_seconds_);
  }

  uint64_t memory_bytes() const {
    return points_.capacity() * sizeof(VisiblePoint) + pixels_.capacity() * sizeof(PixelState) +
           bytes_;
  }
  uint64_t nonfinite() const { return nonfinite_ + bad_samples_; }
  RayCounts rays() const { return rays_; }

 private:
  void eye_pass(uint64_t pass) {
    Timer timer;
    tbb::enumerable_thread_specific<RayCounts> counts;
    tbb::enumerable_thread_specific<uint64_t> bad(0);
    tbb::parallel_for(tbb::blocked_range<int>(0, height_), [&](const tbb::blocked_range<int>& r) {
      Sampler& sampler = *samplers_.local();
      RayCounts& rays = counts.local();
      for (int y = r.begin(); y != r.end(); ++y)
        for (int x = 0; x < width_; ++x) {
          const size_t pi = static_cast<size_t>(y) * width_ + x;
          for (uint32_t s = 0; s < spp_; ++s) {
            const uint64_t index = (pass - 1) * spp_ + s;
            sampler.start(static_cast<uint32_t>(x), static_cast<uint32_t>(y), index);
            sampler.seek(dims::kPixel);
            const Vec2 j = sampler.next_2d();
            Ray ray = camera_.generate({x + j.x, y + j.y});
            ++rays.camera;
            VisiblePoint& vp = points_[pi * spp_ + s];
            Color d = trace_eye(ray, sampler, rays, vp);
            if (!is_finite(d) || min_component(d) < 0 ||
                (vp.valid && (!is_finite(vp.beta) || min_component(vp.beta) < 0))) {
              ++bad.local();
              d = Color();
              vp.valid = false;
            }
            for (int c = 0; c < 3; ++c) pixels_[pi].direct[c] += d[c];
          }
        }
    });
    for (const RayCounts& c : counts) rays_ += c;
    for (uint64_t b : bad) bad_samples_ += b;
    eye_seconds_ += timer.seconds();
  }

  /// The eye path to its visible point: emission on the way and next-event estimation there
  /// (returned), the point itself in vp (vp.valid false when the path ended before one).
  Color trace_eye(Ray ray, Sampler& sampler, RayCounts& rays, VisiblePoint& vp) const {
    vp.valid = false;
    const LightSet& lights = scene_.lights();
    Color total;
    EyePathState st;
    float distance = 0;
    for (int depth = 0;; ++depth) {
      auto hit = scene_.intersect(ray);
      if (depth > 0) ++rays.bounce;
      if (hit) distance += hit->t;
      if (!hit) {
        const Color bg = scene_.background();
        if (!is_black(bg))
          total += st.beta * bg * emission_weight(Strategy::Mis, st.prev_delta, st.prev_pdf, [&] {
                     return lights.pdf_li_environment();
                   });
        return total;
      }
      const Vec3 wo = -ray.d;
      const Color le = scene_.emitted(*hit, wo);
      if (!is_black(le))
        total += st.beta * le * emission_weight(Strategy::Mis, st.prev_delta, st.prev_pdf, [&] {
                   return lights.pdf_li_area(st.prev_p, hit->prim, hit->p, hit->ng);
                 });
      if (depth >= options_.max_depth) return total;
      Shading sh = shade(scene_, *hit, wo);
      const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
      if (!sh.bsdf.is_delta() && !near_specular(sh.bsdf, glossy_alpha_)) {
        // The visible point. Light sampling alone (no MIS): the path ends here, so emission a
        // BSDF sample would find is never counted twice.
        total += st.beta * direct_light(scene_, *hit, sh, wo, sampler, dim, false, rays);
        vp.sh = sh;
        vp.hit = *hit;
        vp.p = hit->p;
        vp.wo = wo;
        vp.beta = st.beta;
        vp.distance = distance;
        vp.valid = !is_black(st.beta);
        return total;
      }
      if (!po_.specular_recursion) return total;
      if (!sh.bsdf.is_delta())
        total += st.beta * direct_light(scene_, *hit, sh, wo, sampler, dim, true, rays);
      auto next =
          continue_path(sh, wo, sampler, dim, depth, options_.rr_depth, st.beta, st.eta_scale);
      const auto spawned = st.advance(next, *hit);
      if (!spawned) return total;
      ray = *spawned;
    }
  }

  /// Folds the pass's photons into every pixel's statistics.
  void gather(const PhotonMap& map) {
    tbb::enumerable_thread_specific<RayCounts> counts;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels_.size(), 64),
                      [&](const tbb::blocked_range<size_t>& r) {
                        PhotonQuery& q = thread_query();
                        RayCounts& rays = counts.local();
                        for (size_t pi = r.begin(); pi != r.end(); ++pi)
                          gather_pixel(pi, map, q, rays);
                      });
    for (const RayCounts& c : counts) rays_ += c;
  }

  /// Pixel pi's share of the pass: its visible points' photons within its radius, folded into
  /// its statistics by the progressive update. The points within kShareSlack radii of the
  /// pixel's first one (on a surface seen directly, all of them: a pixel's footprint is
  /// smaller than its disc) share one kD-tree query of the radius plus their spread, which
  /// each then filters by its own distance; the others query alone. Shared points go first,
  /// so the order of the sums, and the image, do not depend on threads.
  void gather_pixel(size_t pi, const PhotonMap& map, PhotonQuery& q, RayCounts& rays) {
    PixelState& px = pixels_[pi];
    if (px.stats.r2 == 0) first_radius(pi, map, q);
    if (px.stats.r2 == 0) return;  // no visible point yet
    const float radius = static_cast<float>(std::sqrt(px.stats.r2));
    double m = 0, flux[3] = {0, 0, 0};
    auto add = [&](const std::optional<std::pair<double, Color>>& found) {
      if (!found) return;
      m += found->first;
      for (int k = 0; k < 3; ++k) flux[k] += found->second[k];
    };
    const std::span<const VisiblePoint> points(&points_[pi * spp_], spp_);
    const auto first =
        std::find_if(points.begin(), points.end(), [](const VisiblePoint& vp) { return vp.valid; });
    if (first != points.end() && !map.empty()) {
      const Vec3 anchor = first->p;
      // The one rule for sharing: valid and within kShareSlack radii of the first point.
      auto shares = [&](const VisiblePoint& vp) {
        return vp.valid && length(vp.p - anchor) <= kShareSlack * radius;
      };
      float spread = 0;
      for (const VisiblePoint& vp : points)
        if (shares(vp)) spread = std::max(spread, length(vp.p - anchor));
      const std::span<const Neighbor> shared = q.radius(map, anchor, radius + spread);
      for (const VisiblePoint& vp : points)
        if (shares(vp)) add(gather_point(vp, map, shared, radius, rays));
      for (const VisiblePoint& vp : points)  // `shared` is not read after the first query here
        if (vp.valid && !shares(vp))
          add(gather_point(vp, map, q.radius(map, vp.p, radius), radius, rays));
    }
    for (double& f : flux) f /= spp_;
    progressive_update(px.stats, m / spp_, flux, options_.alpha);
  }

  /// One visible point's photons within `radius` among `candidates` (a radius query around
  /// it or around a nearby point of its pixel): how many it accepts and vp.beta times the sum
  /// of f x power over them; nullopt when the point takes nothing from this pass (its nearest
  /// accepted photon is hidden from it, or the sum is not finite).
  std::optional<std::pair<double, Color>> gather_point(const VisiblePoint& vp, const PhotonMap& map,
                                                       std::span<const Neighbor> candidates,
                                                       float radius, RayCounts& rays) const {
    const Vec3 n = vp.sh.frame.n;
    const Vec3 wo_l = vp.sh.frame.to_local(vp.wo);
    const float r2 = radius * radius;
    Color sum;
    double mv = 0;
    const Photon* nearest = nullptr;  // the nearest accepted photon, for the leak test
    Vec3 nearest_n;
    float nearest_d2 = 0;
    for (const Neighbor& nb : candidates) {
      const Photon& ph = map[nb.index];
      const Vec3 to = ph.position - vp.p;
      const float d2 = dot(to, to);
      if (!(d2 <= r2)) continue;
      const Vec3 wi = ph.incoming();
      if (!(dot(wi, vp.sh.ng) > 0)) continue;  // the back side
      Vec3 np = ph.surface_normal();
      if (dot(np, wi) < 0) np = -np;
      if (!(dot(np, n) >= kNormalThreshold)) continue;
      if (!nearest || d2 < nearest_d2) {
        nearest = &ph;
        nearest_n = np;
        nearest_d2 = d2;
      }
      const Vec3 wi_l = vp.sh.frame.to_local(wi);
      mv += 1;
      const Color f = vp.sh.bsdf.eval(wo_l, wi_l) / std::max(std::fabs(wi_l.z), kMinCos);
      sum += f * ph.power;
    }
    // No light leaks (pm's rule, final_gather.h): the nearest accepted photon must be visible
    // from the point, else the point takes nothing from this pass. Able to fail:
    // hard/sealed-box (photons on the floor inside a box).
    if (nearest && !photon_visible(scene_, vp.hit, n, nearest->position, nearest_n, rays))
      return std::nullopt;
    const Color c = vp.beta * sum;
    if (!is_finite(c)) return std::nullopt;
    return std::pair{mv, c};
  }

  /// Sets pixel pi's first radius in the first pass in which it has a visible point: the
  /// larger of kFootprintRadius pixel widths at its visible points' mean eye-path length and
  /// the mean distance of their kFirstPhotons-th nearest photon in this pass's map (r_bound_
  /// where fewer lie within it), bounded by r_bound_ (--max-radius or 5 % of the scene
  /// diagonal). Leaves r2 at 0 without a visible point.
  void first_radius(size_t pi, const PhotonMap& map, PhotonQuery& q) {
    double distance = 0, knn = 0;
    int n = 0;
    for (uint32_t s = 0; s < spp_; ++s) {
      const VisiblePoint& vp = points_[pi * spp_ + s];
      if (!vp.valid) continue;
      ++n;
      distance += vp.distance;
      const auto nb =
          map.empty() ? std::span<const Neighbor>() : q.knn(map, vp.p, kFirstPhotons, r_bound_);
      knn += nb.size() < kFirstPhotons ? r_bound_ : std::sqrt(static_cast<double>(nb.back().dist2));
    }
    if (n == 0) return;
    const int x = static_cast<int>(pi % width_), y = static_cast<int>(pi / width_);
    const Vec3 d0 = camera_.generate({x + 0.5f, y + 0.5f}).d;
    const Vec3 d1 = camera_.generate({x + 1.5f, y + 0.5f}).d;
    const double footprint = kFootprintRadius * (distance / n) * length(d1 - d0);
    const double r = std::min<double>(r_bound_, std::max(footprint, knn / n));
    pixels_[pi].stats.r2 = r * r;
    pixels_[pi].r1 = r;
    if (footprint >= knn / n) ++footprint_pixels_;
  }

  const Scene& scene_;
  const PerspectiveCamera& camera_;
  const RenderOptions& options_;
  const PhotonMappingOptions& po_;
  uint32_t spp_;
  float glossy_alpha_;
  int width_, height_;
  std::vector<PixelState> pixels_;
  std::vector<VisiblePoint> points_;
  std::unique_ptr<Sampler> proto_;
  tbb::enumerable_thread_specific<std::unique_ptr<Sampler>> samplers_;
  float r_bound_ = 0;
  std::atomic<uint64_t> footprint_pixels_{0};
  RayCounts rays_;
  uint64_t emitted_ = 0, bytes_ = 0, bad_samples_ = 0;
  mutable uint64_t nonfinite_ = 0;
  double shoot_seconds_ = 0, gather_seconds_ = 0, eye_seconds_ = 0;
};

}  // namespace

SppmResult render_sppm(const Scene& scene, const PerspectiveCamera& camera,
                       const RenderOptions& options, Film& film, Stats& stats) {
  options.pm.validate();
  Timer timer;
  Sppm sppm(scene, camera, options);
  uint64_t photons = 0;
  const PassCount run =
      run_passes("sppm", options.passes, kSppmDefaultPasses, options.time_budget, timer,
                 options.quiet, [&](uint64_t pass) { photons += sppm.run_pass(pass, stats); });
  const uint64_t pass = run.passes;
  const double last = run.last_pass_seconds;
  sppm.develop(film, pass);
  sppm.add_stats(stats, pass);
  stats.add("sppm.photons_gathered", static_cast<double>(photons), "photons",
            "non-direct photons stored, all passes");
  stats.add("sppm.last_pass_seconds", last, "s", "time of the last pass");
  SppmResult r;
  r.passes = pass;
  r.samples_per_pixel = pass * std::max<uint32_t>(options.spp, 1);
  r.rays = sppm.rays();
  r.nonfinite = sppm.nonfinite();
  return r;
}

}  // namespace caustic
