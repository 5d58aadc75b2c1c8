// Metropolis light transport in primary sample space (Kelemen et al. 2002) over bdpt's path
// sampler, as pbrt-v3's MLTIntegrator runs it, with all of a sample's strategies at once.
//
// A point u of primary sample space (passes/mlt_sampler.h) is one bdpt sample: dimensions 0, 1
// place the camera ray anywhere on the image, the others drive the light and camera subpaths
// (docs/sampling.md). Its contributions F(u) are the MIS-weighted radiance at its film
// position and its light path's t = 1 splats (over width x height, so that E_u[F_j] is pixel
// j's value over width x height), and its scalar worth I(u) the sum of their luminances.
//
// 1. Bootstrap: --bootstrap independent samples (mlt_bootstrap_samples: by default 100000, but
//    no more than the render's mutations) estimate b = E[I] (the image's mean luminance) and
//    keep their worths.
// 2. Chains: each of --chains Markov chains starts at a bootstrap sample chosen in proportion
//    to its worth (importance resampling: the start is distributed as I / b up to the
//    bootstrap's finite size), then runs its share of the mutations (--spp x pixels in all),
//    each a large or small step accepted with probability min(1, I(y) / I(x)). Both the
//    proposal and the current state are splatted, weighted by the acceptance probability
//    (Veach's expected values): F(y) a / I(y) and F(x) (1 - a) / I(x).
// 3. The image is width x height x b / mutations times the splat sums.
//
// Start-up bias: a chain's first states are correlated with its start, which is distributed
// as I / b only as the bootstrap grows; with B bootstrap samples the start-up bias is
// O(1 / B) and it is averaged over every chain's whole run. docs/bidirectional.md states it
// and the `metropolis` study preset measures it.
//
// Determinism: chain c draws from its own streams; rounds of mutations of every chain run in
// parallel and their splats are merged in chain order, so the image is identical at any
// thread count.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/distribution.h"
#include "core/progress.h"
#include "core/rng.h"
#include "passes/bidir.h"
#include "passes/estimators.h"
#include "passes/mlt_sampler.h"

namespace caustic {

namespace {

/// Seeds of the streams: bootstrap sample i, chain c's mutations, chain c's acceptances.
uint64_t bootstrap_seed(uint64_t seed, uint64_t i) { return hash_combine(seed ^ 0x6d6c74b0, i); }
uint64_t chain_seed(uint64_t seed, uint64_t c) { return hash_combine(seed ^ 0x6d6c74c4, c); }
uint64_t accept_seed(uint64_t seed, uint64_t c) { return hash_combine(seed ^ 0x6d6c74ac, c); }
uint64_t stratum_seed(uint64_t seed, uint64_t i) { return hash_combine(seed ^ 0x6d6c7453, i); }

/// Bootstrap sample i of `count`: its own stream, and a film position stratified over the
/// image. The image's pixels in raster order are cut into `count` runs of equal length and
/// sample i lies uniformly in run i (a position t in [i, i + 1) / count of the raster order,
/// its row offset uniform): b's estimate is then a stratified mean, whose error at B samples
/// is that of B / pixels samples per pixel, not that of B uniform positions (a light seen
/// directly over a tenth of a black image: 7 % at B = 2048 for the uniform ones).
PrimarySampleSpace bootstrap_space(const RenderOptions& o, uint64_t i, uint64_t count, int width,
                                   int height) {
  PrimarySampleSpace space(o.mlt.mutation_sigma, o.mlt.large_step_probability,
                           bootstrap_seed(o.seed, i));
  Pcg32 rng(stratum_seed(o.seed, i), mix64(i));
  const double pixels = static_cast<double>(width) * height;
  const double t = (static_cast<double>(i) + rng.next_float()) / static_cast<double>(count);
  const double raster = std::min(t * pixels, std::nextafter(pixels, 0.0));  // pixel + x offset
  const double row = std::floor(raster / width);
  const float u0 = static_cast<float>((raster - row * width) / width);
  const float u1 = static_cast<float>((row + rng.next_float()) / height);
  space.preset(dims::kPixel, std::min(u0, std::nextafter(1.0f, 0.0f)));
  space.preset(dims::kPixel + 1, std::min(u1, std::nextafter(1.0f, 0.0f)));
  return space;
}

/// A sample's contributions: pixels and values (pixel j's value over width x height).
struct Sample {
  std::vector<Splat> contributions;
  double worth = 0;  // I: the sum of their luminances
};

class Evaluator {
 public:
  Evaluator(const BidirSetup& b) : b_(b) {}

  /// The bdpt sample at the sampler's state.
  void operator()(Sampler& sampler, Sample& out, RayCounts& rays) {
    const PerspectiveCamera& camera = b_.camera;
    const int w = camera.width(), h = camera.height();
    sampler.start(0, 0, 0);
    sampler.seek(dims::kPixel);
    const Vec2 u = sampler.next_2d();
    const Vec2 raster{std::min(u.x * w, std::nextafter(static_cast<float>(w), 0.0f)),
                      std::min(u.y * h, std::nextafter(static_cast<float>(h), 0.0f))};
    const uint32_t pixel = static_cast<uint32_t>(raster.y) * static_cast<uint32_t>(w) +
                           static_cast<uint32_t>(raster.x);
    splats_.clear();
    ++rays.camera;
    const Color c = bdpt_sample(b_, sampler, raster, pixel, scratch_, splats_, rays);
    out.contributions.clear();
    out.worth = 0;
    const float per_pixel = 1.0f / (static_cast<float>(w) * static_cast<float>(h));
    auto add = [&](uint32_t p, Color v) {
      if (is_black(v)) return;
      out.contributions.push_back({p, v});
      out.worth += luminance(v);
    };
    add(pixel, c);
    for (const Splat& s : splats_) add(s.pixel, s.value * per_pixel);
    if (!std::isfinite(out.worth) || out.worth < 0) {
      out.contributions.clear();
      out.worth = 0;
      ++nonfinite;
    }
  }
  uint64_t nonfinite = 0;

 private:
  const BidirSetup& b_;
  std::vector<LightVertex> scratch_;
  std::vector<Splat> splats_;
};

struct Chain {
  PrimarySampleSpace space;
  Pcg32 accept_rng;
  Sample current, proposal;
  uint64_t mutations = 0;  // this chain's share of the render
  uint64_t done = 0, accepted = 0, large = 0, large_accepted = 0;
};

/// The bootstrap: every sample's worth, and b.
struct Bootstrap {
  std::vector<double> worth;
  double b = 0;
};

class Mlt {
 public:
  Mlt(const Scene& scene, const PerspectiveCamera& camera, const RenderOptions& o)
      : o_(o), setup_{scene, camera, o.max_depth, o.rr_depth} {
    setup_.set_neighbours();
  }

  RenderResult render() {
    RenderResult result{Film(setup_.camera.width(), setup_.camera.height()), Stats(), 0, {}, {}};
    Stats& st = result.stats;
    st.add_text("method", "mlt");
    Timer timer;
    Timer bootstrap_timer;
    const Bootstrap boot = bootstrap();
    st.add_seconds("mlt: bootstrap", bootstrap_timer.seconds());
    const double pixels = static_cast<double>(setup_.camera.width()) * setup_.camera.height();
    uint64_t total = 0;
    if (boot.b > 0) {
      start_chains(boot);
      total = run_chains(result.film, timer);
      result.film.set_splat_scale(static_cast<double>(total) / (pixels * boot.b));
    }
    result.samples_per_pixel = static_cast<uint64_t>(std::llround(total / pixels));
    add_stats(st, boot, total, pixels, timer.seconds());
    result.rays = rays_;
    return result;
  }

 private:
  Bootstrap bootstrap() {
    Bootstrap boot;
    const uint64_t pixels = static_cast<uint64_t>(setup_.camera.width()) *
                            static_cast<uint64_t>(setup_.camera.height());
    boot.worth.assign(mlt_bootstrap_samples(o_, pixels), 0.0);
    tbb::enumerable_thread_specific<Evaluator> evaluators(std::ref(setup_));
    tbb::enumerable_thread_specific<RayCounts> rays;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, boot.worth.size(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                        Evaluator& eval = evaluators.local();
                        Sample s;
                        for (size_t i = r.begin(); i != r.end(); ++i) {
                          PrimarySampleSpace space =
                              bootstrap_space(o_, i, boot.worth.size(), setup_.camera.width(),
                                              setup_.camera.height());
                          eval(space, s, rays.local());
                          boot.worth[i] = s.worth;
                        }
                      });
    for (const RayCounts& r : rays) rays_ += r;
    for (const Evaluator& e : evaluators) nonfinite_ += e.nonfinite;
    double sum = 0;
    for (double w : boot.worth) sum += w;
    boot.b = sum / static_cast<double>(boot.worth.size());
    return boot;
  }

  /// Each chain at a bootstrap sample drawn in proportion to its worth, reproduced from that
  /// sample's stream, then continued with the chain's own. No more chains than a sixteenth of
  /// the mutations (each chain's start costs a sample, and a chain of fewer steps is little more
  /// than a resampled bootstrap sample).
  void start_chains(const Bootstrap& boot) {
    const uint64_t pixels = static_cast<uint64_t>(setup_.camera.width()) *
                            static_cast<uint64_t>(setup_.camera.height());
    const uint64_t total = o_.time_budget > 0 ? 0 : static_cast<uint64_t>(o_.spp) * pixels;
    const uint64_t n = o_.time_budget > 0
                           ? o_.mlt.chains
                           : std::min<uint64_t>(o_.mlt.chains, std::max<uint64_t>(total / 16, 1));
    const Distribution1D pick(boot.worth);
    chains_.clear();
    chains_.reserve(n);
    for (uint64_t c = 0; c < n; ++c) {
      Pcg32 rng(accept_seed(o_.seed, c), mix64(c));
      const uint32_t start = pick.sample(rng.next_float()).index;
      chains_.push_back({bootstrap_space(o_, start, boot.worth.size(), setup_.camera.width(),
                                         setup_.camera.height()),
                         rng,
                         {},
                         {},
                         total / n + (c < total % n ? 1 : 0)});
    }
    tbb::enumerable_thread_specific<Evaluator> evaluators(std::ref(setup_));
    tbb::enumerable_thread_specific<RayCounts> rays;
    tbb::parallel_for(size_t(0), chains_.size(), [&](size_t c) {
      Chain& chain = chains_[c];
      evaluators.local()(chain.space, chain.current, rays.local());
      chain.space.reseed(chain_seed(o_.seed, c));
    });
    for (const RayCounts& r : rays) rays_ += r;
  }

  /// One mutation of a chain, its expected-value splats appended to `out`.
  static void mutate(Chain& ch, Evaluator& eval, std::vector<Splat>& out, RayCounts& rays) {
    ch.space.begin_proposal();
    eval(ch.space, ch.proposal, rays);
    const double ix = ch.current.worth, iy = ch.proposal.worth;
    const double a = ix > 0 ? std::min(1.0, iy / ix) : 1.0;
    if (iy > 0)
      for (const Splat& s : ch.proposal.contributions)
        out.push_back({s.pixel, s.value * static_cast<float>(a / iy)});
    if (ix > 0 && a < 1)
      for (const Splat& s : ch.current.contributions)
        out.push_back({s.pixel, s.value * static_cast<float>((1 - a) / ix)});
    ch.large += ch.space.large_step();
    if (ch.accept_rng.next_float() < a) {
      std::swap(ch.current, ch.proposal);
      ch.space.accept();
      ++ch.accepted;
      ch.large_accepted += ch.space.large_step();
    } else {
      ch.space.reject();
    }
    ++ch.done;
  }

  /// Rounds of mutations of every chain until each has done its share (or the time is spent);
  /// the mutations done in all.
  uint64_t run_chains(Film& film, const Timer& timer) {
    const bool timed = o_.time_budget > 0;
    uint64_t total = 0;
    for (const Chain& c : chains_) total += c.mutations;
    Progress progress("mlt", timed ? o_.time_budget : static_cast<double>(total), o_.quiet);
    const uint64_t per_round = std::max<uint64_t>(1, (1u << 16) / chains_.size());
    std::vector<std::vector<Splat>> splats(chains_.size());
    tbb::enumerable_thread_specific<Evaluator> evaluators(std::ref(setup_));
    tbb::enumerable_thread_specific<RayCounts> rays;
    uint64_t done = 0;
    for (bool more = true; more;) {
      tbb::parallel_for(size_t(0), chains_.size(), [&](size_t c) {
        Chain& ch = chains_[c];
        splats[c].clear();
        const uint64_t n = timed ? per_round : std::min(per_round, ch.mutations - ch.done);
        for (uint64_t i = 0; i < n; ++i) mutate(ch, evaluators.local(), splats[c], rays.local());
      });
      uint64_t round = 0;
      for (size_t c = 0; c < chains_.size(); ++c) {
        for (const Splat& s : splats[c])
          if (is_finite(s.value))
            film.splat(static_cast<int>(s.pixel % film.width()),
                       static_cast<int>(s.pixel / film.width()), s.value);
        round += chains_[c].done;
      }
      if (timed) {
        progress.set_fraction(timer.seconds() / o_.time_budget);
        more = timer.seconds() < o_.time_budget;
      } else {
        progress.add(static_cast<double>(round - done));
        more = round < total;
      }
      done = round;
    }
    progress.finish();
    for (const RayCounts& r : rays) rays_ += r;
    for (const Evaluator& e : evaluators) nonfinite_ += e.nonfinite;
    return done;
  }

  void add_stats(Stats& st, const Bootstrap& boot, uint64_t mutations, double pixels,
                 double seconds) const {
    uint64_t accepted = 0, large = 0, large_accepted = 0;
    for (const Chain& c : chains_) {
      accepted += c.accepted;
      large += c.large;
      large_accepted += c.large_accepted;
    }
    const double m = std::max<double>(static_cast<double>(mutations), 1);
    st.add("width", setup_.camera.width(), "px");
    st.add("height", setup_.camera.height(), "px");
    st.add("samples_per_pixel", mutations / pixels, "mutations/px", "mutations per pixel");
    st.add("mlt_bootstrap_samples", static_cast<double>(boot.worth.size()), "samples",
           "bootstrap samples");
    st.add("mlt_b", boot.b, "W m^-2 sr^-1", "b: the image's mean luminance (bootstrap)");
    st.add("mlt_chains", static_cast<double>(chains_.size()), "chains", "Markov chains");
    st.add("mlt_mutations", static_cast<double>(mutations), "mutations", "mutations");
    st.add("mlt_acceptance", accepted / m, "", "accepted proposals (fraction)");
    st.add("mlt_large_step_acceptance", large ? large_accepted / double(large) : 0.0, "",
           "accepted large steps (fraction)");
    st.add("rays", static_cast<double>(rays_.total()), "rays", "rays traced");
    st.add("camera_rays", static_cast<double>(rays_.camera), "rays", "camera rays");
    st.add("bounce_rays", static_cast<double>(rays_.bounce), "rays", "bounce rays");
    st.add("shadow_rays", static_cast<double>(rays_.shadow), "rays", "shadow/connection rays");
    st.add("rays_per_second", seconds > 0 ? rays_.total() / seconds : 0.0, "rays/s",
           "rays per second");
    st.add("nonfinite_samples", static_cast<double>(nonfinite_), "samples",
           "non-finite samples dropped");
    st.add_seconds("render", seconds);
  }

  const RenderOptions& o_;
  BidirSetup setup_;
  std::vector<Chain> chains_;
  RayCounts rays_;
  uint64_t nonfinite_ = 0;
};

}  // namespace

RenderResult render_mlt(const Scene& scene, const PerspectiveCamera& camera,
                        const RenderOptions& options) {
  return Mlt(scene, camera, options).render();
}

}  // namespace caustic
