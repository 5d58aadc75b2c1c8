// The tile driver shared by all passes: tiles rendered in parallel with TBB, each pixel
// sample seeded by (seed, pixel, sample index) so that results do not depend on thread
// count or scheduling; progressive rounds for time budgets; stats.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <cmath>
#include <stdexcept>

#include "core/progress.h"
#include "passes/estimators.h"
#include "passes/pass.h"
#include "passes/pass_loop.h"
#include "passes/pass_size.h"
#include "passes/pm.h"
#include "passes/radiosity.h"
#include "passes/sppm.h"
#include "passes/strategy_images.h"
#include "photon/progressive.h"

namespace caustic {

namespace {

constexpr int kTile = 16;
/// Most camera samples handed to an estimator at once (path_li: two packets' worth).
constexpr size_t kMaxBatch = 2 * Scene::kPacketSize;

struct Tile {
  int x0, y0, x1, y1;
};

/// The tiles covering `window` (a crop, or the whole frame), on the frame's tile grid.
std::vector<Tile> make_tiles(PixelWindow window) {
  std::vector<Tile> tiles;
  for (int y = window.y0; y < window.y1; y += kTile)
    for (int x = window.x0; x < window.x1; x += kTile)
      tiles.push_back({x, y, std::min(x + kTile, window.x1), std::min(y + kTile, window.y1)});
  return tiles;
}

PixelWindow render_window(const PerspectiveCamera& camera, const RenderOptions& options) {
  const PixelWindow& c = options.crop;
  if (c.empty()) return {0, 0, camera.width(), camera.height()};
  if (c.x0 < 0 || c.y0 < 0 || c.x1 > camera.width() || c.y1 > camera.height())
    throw std::invalid_argument("crop " + std::to_string(c.x0) + "," + std::to_string(c.y0) + "," +
                                std::to_string(c.x1) + "," + std::to_string(c.y1) +
                                " lies outside the " + std::to_string(camera.width()) + " x " +
                                std::to_string(camera.height()) + " frame");
  return c;
}

}  // namespace

bool traces_camera_rays(Method method) { return method == Method::Path; }

namespace {

PacketEstimator estimator_for(Method m) {
  switch (m) {
    case Method::Raycast:
      return raycast_li;
    case Method::Whitted:
      return whitted_li;
    case Method::Path:
      return path_li;
    case Method::Radiosity:
      return radiosity_li;
    case Method::Distribution:
      return distribution_li;
    case Method::Light:  // light tracing, bdpt and vcm splat (Driver::splat_sample)
    case Method::Bdpt:
    case Method::Vcm:
    case Method::Mlt:   // its own loop (render_mlt)
    case Method::Sppm:  // its own loop (render_sppm)
    case Method::Pm:
    case Method::PmDirect:
    case Method::Lightmap:
      return nullptr;
  }
  return nullptr;
}

/// First-hit albedo, normal and depth for the auxiliary layers.
void add_aux(const Scene& scene, const Ray& ray, Film& film, int x, int y) {
  auto hit = scene.intersect(ray);
  if (!hit) {
    film.add_aux(x, y, {}, {}, 0);
    return;
  }
  Bsdf b = scene.bsdf(*hit);
  Vec3 n = dot(hit->ns, ray.d) > 0 ? -hit->ns : hit->ns;
  film.add_aux(x, y, b.color, n, hit->t);
}

struct Round {
  uint64_t first;
  uint32_t count;
};

class Driver {
 public:
  Driver(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& options,
         const PhotonMapping* pm, const Lightmaps* radiosity = nullptr,
         BidirectionalPass* bidir = nullptr)
      : scene_(scene),
        camera_(camera),
        options_(options),
        ctx_{scene, options, pm, radiosity, bidir},
        tiles_(make_tiles(render_window(camera, options))),
        proto_(make_sampler(options.sampler, options.seed, std::max<uint32_t>(options.spp, 1))),
        samplers_([this] { return proto_->clone(); }),
        bidir_(bidir) {
    if (bidir && options.method == Method::Bdpt && options.bdpt.strategy_images)
      strategies_ = std::make_unique<StrategyImages>(
          camera.width(), camera.height(), std::min(options.bdpt.strategy_depth, options.max_depth),
          tiles_.size());
  }

  /// Samples r.first .. r.first + r.count - 1 of every pixel of the window. A bidirectional
  /// pass takes them in rounds of at most its max_round() (vcm: one iteration), each prepared
  /// first (vcm traces the iteration's light paths and builds its merging grid).
  void run_round(Round r, Film& film, Progress& progress) {
    const uint32_t most = bidir_ ? bidir_->max_round() : UINT32_MAX;
    for (uint32_t done = 0; done < r.count;) {
      const uint32_t n = std::min(most, r.count - done);
      if (bidir_) {
        RayCounts rays;
        merge_splats(bidir_->prepare(r.first + done, n, rays), film);
        add_counts(rays, 0, {});
      }
      trace_round({r.first + done, n}, film, progress);
      done += n;
    }
  }

  /// bdpt's strategy images, developed for `spp` samples per pixel (empty unless asked for).
  std::vector<StrategyImage> strategy_images(uint64_t spp) const {
    return strategies_ ? strategies_->develop(static_cast<double>(spp))
                       : std::vector<StrategyImage>{};
  }

 private:
  void trace_round(Round r, Film& film, Progress& progress) {
    const bool light = !estimator_for(options_.method) && !ctx_.pm;
    std::vector<std::vector<Splat>> splats(light ? tiles_.size() : 0);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, tiles_.size(), 1),
        [&](const tbb::blocked_range<size_t>& range) {
          Sampler& sampler = *samplers_.local();
          for (size_t ti = range.begin(); ti != range.end(); ++ti) {
            TileState ts(options_.method);
            trace_tile(ti, r, film, sampler, ts, light ? &splats[ti] : nullptr);
            add_counts(ts.rays, ts.bad, ts.pm_counts);
            if (options_.time_budget <= 0) progress.add(r.count);
          }
        },
        tbb::simple_partitioner());
    merge_splats(splats, film);
  }

  /// One tile's camera samples on their way through the estimator. Camera rays go out in
  /// packets of consecutive (pixel, sample) pairs of the tile, traced together (coherent, ~3x
  /// cheaper per ray), and the estimator gets the packet. It restarts the sampler at each
  /// sample: the sampler's values depend only on (pixel, index, dimension), so the result is
  /// that of one sample at a time. (An estimator that traces its camera rays itself takes up to
  /// kMaxBatch samples at once, and traces them in packets of Scene::kPacketSize.)
  struct TileState {
    explicit TileState(Method m)
        : li(estimator_for(m)),
          self_traced(li && traces_camera_rays(m)),
          batch_size(self_traced ? kMaxBatch : Scene::kPacketSize) {}
    PacketEstimator li;
    bool self_traced;
    size_t batch_size;
    std::array<CameraSample, kMaxBatch> batch;
    std::array<Ray, kMaxBatch> cam_rays;
    std::array<std::optional<SurfaceHit>, Scene::kPacketSize> hits;
    std::array<PmSample, kMaxBatch>
        parts;  // pm's components, reset per sample (not per packet: path never reads them)
    size_t queued = 0;
    RayCounts rays;
    PmCounters pm_counts;
    uint64_t bad = 0;
  };

  /// Every sample of round r in tile ti; `splats` collects the splatting methods' light paths
  /// (null for the others).
  void trace_tile(size_t ti, Round r, Film& film, Sampler& sampler, TileState& ts,
                  std::vector<Splat>* splats) {
    const Tile& t = tiles_[ti];
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x)
        for (uint32_t s = 0; s < r.count; ++s) {
          const SampleId id{static_cast<uint32_t>(x), static_cast<uint32_t>(y), r.first + s};
          sampler.start(id.x, id.y, id.index);
          if (splats) {  // light tracing, bdpt, vcm
            splat_sample(sampler, id, film, ts.rays, *splats, ti, ts.bad);
            continue;
          }
          sampler.seek(dims::kPixel);
          Vec2 j = sampler.next_2d();
          ts.batch[ts.queued].id = id;
          ts.cam_rays[ts.queued] = camera_.generate({x + j.x, y + j.y});
          ++ts.rays.camera;
          if (++ts.queued == ts.batch_size) flush(ts, sampler, film);
        }
    flush(ts, sampler, film);
  }

  /// Traces and estimates the queued samples and adds them to the film.
  void flush(TileState& ts, Sampler& sampler, Film& film) {
    if (ts.queued == 0) return;
    if (!ts.self_traced) scene_.intersect_packet(std::span(ts.cam_rays.data(), ts.queued), ts.hits);
    for (size_t k = 0; k < ts.queued; ++k) {
      ts.batch[k].ray = ts.cam_rays[k];
      ts.batch[k].traced = !ts.self_traced;
      if (!ts.self_traced) ts.batch[k].hit = ts.hits[k];
    }
    const std::span<CameraSample> packet(ts.batch.data(), ts.queued);
    if (const PhotonMapping* pm = ctx_.pm) {
      each_sample(packet, sampler, [&](const CameraSample& c) {
        PmSample& part = ts.parts[&c - ts.batch.data()];
        part = PmSample();
        return pm->li(c.ray, c.hit, sampler, ts.rays, c.id, part);
      });
    } else {
      ts.li(ctx_, packet, sampler, ts.rays);
    }
    for (size_t k = 0; k < ts.queued; ++k) record(ts, k, film);
    ts.queued = 0;
  }

  /// Sample k of the flushed packet into the film (a non-finite or negative one as 0, counted),
  /// with pm's components and counters and the auxiliary layers.
  void record(TileState& ts, size_t k, Film& film) {
    const int x = static_cast<int>(ts.batch[k].id.x), y = static_cast<int>(ts.batch[k].id.y);
    Color l = ts.batch[k].radiance;
    PmSample& ps = ts.parts[k];
    if (!is_finite(l) || min_component(l) < 0) {
      ++ts.bad;
      l = Color();
      ps = PmSample();
    }
    film.add(x, y, l);
    if (ctx_.pm) {
      ts.pm_counts.interpolated += ps.interpolated;
      ts.pm_counts.computed += ps.computed;
      if (film.layers().any_component()) add_components(film, x, y, ps);
    }
    if (film.layers().albedo || film.layers().normal || film.layers().depth)
      add_aux(scene_, ts.cam_rays[k], film, x, y);
  }

  static void add_components(Film& film, int x, int y, const PmSample& ps) {
    film.add_component(x, y, FilmComponent::Direct, ps.direct);
    film.add_component(x, y, FilmComponent::Specular, ps.specular);
    film.add_component(x, y, FilmComponent::Caustic, ps.caustic);
    film.add_component(x, y, FilmComponent::Indirect, ps.indirect);
    film.add_component(
        x, y, FilmComponent::Cache,
        Color(static_cast<float>(ps.interpolated), static_cast<float>(ps.computed), 0));
  }

  /// A sample that splats: light tracing's light path, or bdpt's and vcm's camera sample
  /// (whose light path splats too).
  void splat_sample(Sampler& sampler, SampleId id, Film& film, RayCounts& rays,
                    std::vector<Splat>& splats, size_t tile, uint64_t& bad) {
    if (!bidir_) {
      light_trace(ctx_, camera_, sampler, rays, splats);
      return;
    }
    sampler.seek(dims::kPixel);
    const Vec2 j = sampler.next_2d();
    ++rays.camera;
    StrategySink* sink = strategies_ ? &strategies_->tile(tile) : nullptr;
    Color l = bidir_->li(sampler, id, {id.x + j.x, id.y + j.y}, rays, splats, sink);
    if (!is_finite(l) || min_component(l) < 0) {
      ++bad;
      l = Color();
    }
    film.add(static_cast<int>(id.x), static_cast<int>(id.y), l);
  }

  /// The round's splats, merged in tile order: deterministic.
  void merge_splats(const std::vector<std::vector<Splat>>& splats, Film& film) {
    for (const auto& tile_splats : splats)
      for (const Splat& s : tile_splats) {
        if (!is_finite(s.value)) {
          ++nonfinite_;
          continue;
        }
        film.splat(static_cast<int>(s.pixel % camera_.width()),
                   static_cast<int>(s.pixel / camera_.width()), s.value);
      }
    if (strategies_) strategies_->merge_splats();
  }

 public:
  /// The maps and cache the next rounds read (progressive pm: a new set per photon pass).
  void set_pm(const PhotonMapping* pm) { ctx_.pm = pm; }

  RayCounts rays() const {
    return {camera_rays_.load(), bounce_rays_.load(), shadow_rays_.load(), gather_rays_.load(),
            skipped_.load()};
  }
  PmCounters pm_counters() const { return {interpolated_.load(), computed_.load()}; }
  uint64_t nonfinite() const { return nonfinite_.load(); }
  size_t tile_count() const { return tiles_.size(); }

 private:
  void add_counts(const RayCounts& r, uint64_t bad, const PmCounters& pm) {
    camera_rays_ += r.camera;
    bounce_rays_ += r.bounce;
    shadow_rays_ += r.shadow;
    gather_rays_ += r.gather;
    skipped_ += r.shadow_skipped;
    nonfinite_ += bad;
    interpolated_ += pm.interpolated;
    computed_ += pm.computed;
  }

  const Scene& scene_;
  const PerspectiveCamera& camera_;
  const RenderOptions& options_;
  EstimatorContext ctx_;
  std::vector<Tile> tiles_;
  std::unique_ptr<Sampler> proto_;
  tbb::enumerable_thread_specific<std::unique_ptr<Sampler>> samplers_;
  std::atomic<uint64_t> camera_rays_{0}, bounce_rays_{0}, shadow_rays_{0}, gather_rays_{0},
      skipped_{0}, nonfinite_{0};
  std::atomic<uint64_t> interpolated_{0}, computed_{0};
  BidirectionalPass* bidir_ = nullptr;
  std::unique_ptr<StrategyImages> strategies_;
};

/// Whether a method's film holds splats (pixel = splat sum / light paths), and so its light
/// path count: samples per pixel x pixels.
bool splats_light_paths(Method m) {
  return m == Method::Light || m == Method::Bdpt || m == Method::Vcm;
}

std::unique_ptr<BidirectionalPass> make_bidirectional(const Scene& scene,
                                                      const PerspectiveCamera& camera,
                                                      const RenderOptions& options) {
  if (options.method == Method::Bdpt) return make_bdpt(scene, camera, options);
  if (options.method == Method::Vcm) return make_vcm(scene, camera, options);
  return nullptr;
}

}  // namespace

namespace {

/// Progressive pm (docs/pm.md): photon passes, each with fresh maps (seeds from the pass index,
/// radii shrunk by photon/progressive.h), radiance photons and cache, and `spp` samples per
/// pixel that continue the sample sequence; the film's mean over all samples is the running
/// mean of the passes. Under a time budget the passes, shooting and cache included, run until
/// it is spent (at least one). A pass range (docs/farm.md) runs passes pass_begin..pass_end-1
/// (0-based) only, each as in the whole render. The first pass's stage figures go to `stats`.
struct PassesRun {
  uint64_t samples_per_pixel = 0;
  double last_pass_seconds = 0;
  uint32_t pass_spp = 1;  // samples per pixel of each pass
};

/// Every pass's size: photons per map and samples per pixel, and who chose them.
void add_pass_size_stats(Stats& st, const PassSize& size, const RenderOptions& options) {
  if (options.pm.global_map)
    st.add("pm.pass_global_photons", static_cast<double>(size.global_photons), "photons",
           "global photons stored per pass (target)");
  if (options.pm.caustic_map)
    st.add("pm.pass_caustic_photons", static_cast<double>(size.caustic_photons), "photons",
           "caustic photons stored per pass (target)");
  st.add("pm.pass_spp", size.spp, "samples/px", "samples per pixel per pass");
  st.add_text("pm.pass_size", size.sized ? "chosen for the time budget (docs/pm.md)" : "as given",
              "who chose the pass size");
}

PassesRun render_pm_passes(const Scene& scene, const PerspectiveCamera& camera,
                           const RenderOptions& options, Driver& driver,
                           std::unique_ptr<PhotonMapping>& pm, RenderResult& result, Timer& timer) {
  const PassSize size = pass_size(options);
  const uint32_t spp = std::max<uint32_t>(size.spp, 1);
  RenderOptions pass_options = options;
  pass_options.pm.global_photons = size.global_photons;
  pass_options.pm.caustic_photons = size.caustic_photons;
  pass_options.spp = spp;
  Stats scratch;
  double maps_seconds = 0;
  const uint64_t skipped = options.pass_end > 0 ? options.pass_begin : 0;
  const uint64_t passes = options.pass_end > 0 ? options.pass_end - skipped : options.passes;
  const PassCount run = run_passes(
      std::string(method_name(options.method)) + " passes", passes, 1, options.time_budget, timer,
      options.quiet, [&](uint64_t run_pass) {
        const uint64_t pass = skipped + run_pass;  // the whole render's pass index (1-based)
        pass_options.seed = progressive_pass_seed(options.seed, pass);
        pass_options.quiet = options.quiet || run_pass > 1;
        pm.reset();  // the previous pass's maps and cache go before the next ones are built
        Timer maps_timer;
        pm = std::make_unique<PhotonMapping>(scene, camera, pass_options,
                                             run_pass == 1 ? result.stats : scratch, &result.film,
                                             pass);
        maps_seconds += maps_timer.seconds();
        driver.set_pm(pm.get());
        Progress quiet_progress("", 1, true);
        driver.run_round({(pass - 1) * spp, spp}, result.film, quiet_progress);
      });
  const uint64_t pass = skipped + run.passes;
  const double last = run.last_pass_seconds;
  Stats& st = result.stats;
  st.add("pm.passes", static_cast<double>(run.passes), "passes", "photon passes");
  st.add("pm.alpha", options.alpha, "", "progressive alpha");
  st.add("pm.last_radius_scale", std::sqrt(progressive_radius2_scale(pass, options.alpha)), "",
         "last pass's search radius / the first's");
  st.add_seconds("pm: maps and cache, all passes", maps_seconds);
  st.add("pm.last_pass_seconds", last, "s", "time of the last photon pass");
  add_pass_size_stats(st, size, options);
  return {run.passes * spp, last, spp};
}

}  // namespace

namespace {

/// The figures every render reports: size, samples, rays by kind, ray rate, dropped samples.
/// sppm's (`eye_passes`) count its visible points and the rays of its eye passes.
void add_image_stats(Stats& st, const PerspectiveCamera& camera, const RenderResult& result,
                     Method method, double seconds, uint64_t nonfinite, bool eye_passes) {
  st.add("width", camera.width(), "px");
  st.add("height", camera.height(), "px");
  if (eye_passes)
    st.add("samples_per_pixel", static_cast<double>(result.samples_per_pixel), "samples/px",
           "visible points per pixel, all passes");
  else
    st.add("samples_per_pixel", static_cast<double>(result.samples_per_pixel),
           method == Method::Light ? "light paths/px" : "samples/px", "samples per pixel");
  st.add("rays", static_cast<double>(result.rays.total()), "rays",
         eye_passes ? "rays traced (eye passes)" : "rays traced");
  st.add("camera_rays", static_cast<double>(result.rays.camera), "rays", "camera rays");
  st.add("bounce_rays", static_cast<double>(result.rays.bounce), "rays", "bounce rays");
  st.add("shadow_rays", static_cast<double>(result.rays.shadow), "rays", "shadow/connection rays");
  st.add("rays_per_second", seconds > 0 ? result.rays.total() / seconds : 0.0, "rays/s",
         eye_passes ? "rays per second (eye passes)" : "rays per second");
  st.add("nonfinite_samples", static_cast<double>(nonfinite), "samples",
         "non-finite samples dropped");
}

/// sppm's render: its own passes (passes/sppm.h) and figures.
RenderResult render_sppm_image(const Scene& scene, const PerspectiveCamera& camera,
                               const RenderOptions& options) {
  RenderResult result{Film(camera.width(), camera.height(), options.layers), Stats(), 0, {}, {}};
  Timer timer;
  result.stats.add_text("method", std::string(method_name(options.method)));
  SppmResult r = render_sppm(scene, camera, options, result.film, result.stats);
  const double seconds = timer.seconds();
  result.samples_per_pixel = r.samples_per_pixel;
  result.rays = r.rays;
  add_image_stats(result.stats, camera, result, options.method, seconds, r.nonfinite, true);
  result.stats.add_seconds("render", seconds);
  return result;
}

/// Eye samples from sample index `done` on until the budget on `timer` is spent (per_spp: the
/// expected seconds of one sample per pixel, 0 if unknown: then at least one round runs), in
/// rounds that double while they fit. The samples per pixel rendered in all.
uint64_t timed_rounds(Driver& driver, Film& film, const RenderOptions& options, const Timer& timer,
                      const std::string& label, uint64_t done, double per_spp) {
  if (options.time_budget - timer.seconds() < per_spp) return done;
  Progress progress(label, options.time_budget, options.quiet);
  uint32_t chunk = 1;
  for (;;) {
    Timer round_timer;
    driver.run_round({done, chunk}, film, progress);
    done += chunk;
    double elapsed = timer.seconds();
    per_spp = round_timer.seconds() / chunk;
    progress.set_fraction(elapsed / options.time_budget);
    double left = options.time_budget - elapsed;
    if (left < per_spp) break;
    chunk = static_cast<uint32_t>(std::clamp(std::floor(left / per_spp), 1.0, 2.0 * chunk));
  }
  progress.finish();
  return done;
}

/// The samples of a render that is neither in passes nor timed: all of --spp, or a sample
/// range's [begin, end) as the whole render renders them (same seeds).
uint64_t fixed_samples(Driver& driver, Film& film, const RenderOptions& options,
                       const std::string& label) {
  const uint64_t begin = options.sample_end > 0 ? options.sample_begin : 0;
  const uint64_t end = options.sample_end > 0 ? options.sample_end : options.spp;
  const auto count = static_cast<uint32_t>(end - begin);
  Progress progress(label, static_cast<double>(count) * driver.tile_count(), options.quiet);
  driver.run_round({begin, count}, film, progress);
  progress.finish();
  return count;
}

/// The eye samples of a render: pm's photon passes (then, under --time, more samples from the
/// last maps for what is left of the budget: less than a pass when the passes were not capped),
/// rounds until a time budget is spent,
/// or a fixed count. The samples per pixel rendered in all.
uint64_t eye_samples(const Scene& scene, const PerspectiveCamera& camera,
                     const RenderOptions& options, Driver& driver,
                     std::unique_ptr<PhotonMapping>& pm, RenderResult& result, Timer& timer,
                     bool in_passes) {
  const std::string label(method_name(options.method));
  if (in_passes) {
    const PassesRun run = render_pm_passes(scene, camera, options, driver, pm, result, timer);
    if (options.time_budget > 0 && options.pass_end == 0)
      return timed_rounds(driver, result.film, options, timer, label, run.samples_per_pixel,
                          run.last_pass_seconds / static_cast<double>(run.pass_spp));
    return run.samples_per_pixel;
  }
  if (options.time_budget > 0)
    return timed_rounds(driver, result.film, options, timer, label, 0, 0);
  return fixed_samples(driver, result.film, options, label);
}

/// bdpt's and vcm's figures, and distribution's rays per pixel.
void add_solver_stats(Stats& st, const RenderOptions& options, const PerspectiveCamera& camera,
                      const RenderResult& result, const BidirectionalPass* bidir) {
  if (bidir) bidir->add_stats(st, result.samples_per_pixel);
  if (options.method == Method::Distribution)
    st.add("rays_per_pixel",
           static_cast<double>(result.rays.total()) / (camera.width() * camera.height()), "rays/px",
           "rays per pixel");
}

/// The method's own figures (pm's image pass, path's strategy and termination).
void add_method_stats(Stats& st, const RenderOptions& options, const PhotonMapping* pm,
                      const Driver& driver, const RenderResult& result, double image_seconds,
                      bool in_passes, bool prepass) {
  if (pm) {
    st.add_seconds("pm: gathering (image pass)", image_seconds);
    pm->add_image_stats(st, result.rays, driver.pm_counters());
    if (!in_passes) st.add("pm.passes", 1, "passes", "photon passes");
    return;
  }
  if (!prepass) st.add_text("method", std::string(method_name(options.method)));
  if (options.method != Method::Path) return;
  st.add_text("strategy", std::string(strategy_name(options.strategy)), "direct-light strategy");
  st.add_text("termination", std::string(termination_name(options.termination)));
  if (options.termination == Termination::Fractional)
    st.add("fractional_threshold", options.fractional_threshold, "of the camera path's throughput");
}

}  // namespace

RenderResult render(const Scene& scene, const PerspectiveCamera& camera,
                    const RenderOptions& options) {
  options.validate();
  render_window(camera, options);  // a crop outside the frame fails before any work
  Film::check_memory(camera.width(), camera.height(), options.layers);
  if (options.method == Method::Mlt) return render_mlt(scene, camera, options);
  if (options.method == Method::Sppm) return render_sppm_image(scene, camera, options);
  if (options.method == Method::Distribution)
    check_distribution_cost(options, camera.width(), camera.height());
  RenderResult result{Film(camera.width(), camera.height(), options.layers), Stats(), 0, {}, {}};
  Timer timer;
  std::string label(method_name(options.method));
  const bool photon_mapping = uses_photon_maps(options.method);
  // Photon passes: --passes above 1, or --time without --passes 1 (one-pass pm under --time).
  const bool in_passes = photon_mapping && renders_in_passes(options.method) &&
                         (options.passes > 1 || (options.time_budget > 0 && options.passes != 1));
  const bool prepass = photon_mapping || options.method == Method::Radiosity;
  if (prepass) result.stats.add_text("method", label);  // first, as for every method
  std::unique_ptr<PhotonMapping> pm;
  if (photon_mapping && !in_passes)
    pm = std::make_unique<PhotonMapping>(scene, camera, options, result.stats, &result.film);
  std::optional<RadiosityLightmaps> rad;
  if (options.method == Method::Radiosity)
    rad = radiosity_lightmaps(scene, options.radiosity, result.stats, options.quiet);
  std::unique_ptr<BidirectionalPass> bidir = make_bidirectional(scene, camera, options);
  Driver driver(scene, camera, options, pm.get(), rad ? &rad->maps : nullptr, bidir.get());
  Timer image_timer;
  result.samples_per_pixel =
      eye_samples(scene, camera, options, driver, pm, result, timer, in_passes);
  if (splats_light_paths(options.method))
    result.film.set_splat_scale(static_cast<double>(result.samples_per_pixel) * camera.width() *
                                camera.height());
  result.strategies = driver.strategy_images(result.samples_per_pixel);
  double seconds = timer.seconds();
  result.rays = driver.rays();
  Stats& st = result.stats;
  add_method_stats(st, options, pm.get(), driver, result, image_timer.seconds(), in_passes,
                   prepass);
  add_image_stats(st, camera, result, options.method, seconds, driver.nonfinite(), false);
  add_solver_stats(st, options, camera, result, bidir.get());
  st.add_seconds("render", seconds);
  return result;
}

}  // namespace caustic
