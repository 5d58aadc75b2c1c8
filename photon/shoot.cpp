// The photon shooting pass (see photon/shoot.h and docs/photons.md).
//
// Dimension allocation (core/sampler.h): emission takes bounce 0 (kLightChoice for the light,
// kLightPoint for the point on it, kBsdfDir for the direction, as the light tracer does);
// the k-th surface hit (k >= 1) takes bounce k (kBsdfLobe, kBsdfDir, kRoulette).
//
// Importance transport: refraction is not scaled by 1/eta^2 (Transport::Importance), and
// shading normals get the adjoint correction |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|) (Veach 1997,
// section 5.3), exactly as passes/light.cpp does.
#include "photon/shoot.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "core/progress.h"

namespace caustic {

namespace {

enum class MapKind { Global, Caustic, Shadow };

const char* map_name(MapKind k) {
  switch (k) {
    case MapKind::Global:
      return "global";
    case MapKind::Caustic:
      return "caustic";
    case MapKind::Shadow:
      return "shadow";
  }
  return "?";
}

/// Why a map could store (almost) nothing, in the scene's terms.
const char* starved_reason(MapKind k) {
  switch (k) {
    case MapKind::Global:
      return "the lights barely reach a non-specular surface";
    case MapKind::Caustic:
      return "the lights barely reach an ideal specular surface that leads on to a non-specular "
             "one";
    case MapKind::Shadow:
      return "the lights' rays barely hit any surface";
  }
  return "";
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Each map has its own emission sequence: the sampler seed is the user's seed hashed with
/// the map's identity.
uint64_t map_seed(uint64_t seed, MapKind k) {
  return splitmix64(seed ^ splitmix64(0x70686f746f6e0000ULL + static_cast<uint64_t>(k)));
}

/// "12", "6.4k", "6.4M", "1.2G".
std::string format_count(uint64_t n) {
  char buf[32];
  if (n < 1000)
    std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(n));
  else if (n < 1000000)
    std::snprintf(buf, sizeof buf, "%.1fk", n / 1e3);
  else if (n < 1000000000)
    std::snprintf(buf, sizeof buf, "%.1fM", n / 1e6);
  else
    std::snprintf(buf, sizeof buf, "%.1fG", n / 1e9);
  return buf;
}

/// What one batch of photon paths produced. Powers are path fluxes, not yet divided by the
/// number of emitted paths; ends[j] is the photon count after path j of the batch.
struct BatchOut {
  std::vector<Photon> photons;
  std::vector<PhotonHit> hits;  // parallel to photons when hit records are on
  std::vector<uint64_t> ends;
  uint64_t rays = 0, nonfinite = 0;
};

class PathTracer {
 public:
  PathTracer(const Scene& scene, const ShootOptions& o, MapKind kind)
      : scene_(scene), o_(o), kind_(kind), record_hits_(o.record_hits && kind == MapKind::Global) {}

  void trace(Sampler& s, uint64_t index, BatchOut& out) const {
    s.start(0, 0, index);
    const uint32_t dim = dims::bounce(0);
    s.seek(dim + dims::kLightChoice);
    float u_choice = s.next_1d();
    Vec2 u_pos = s.next_2d();
    s.seek(dim + dims::kBsdfDir);
    Vec2 u_dir = s.next_2d();
    auto e = scene_.lights().sample_le(u_choice, u_pos, u_dir);
    if (!e) return;
    if (!is_finite(e->weight) || min_component(e->weight) < 0) {
      ++out.nonfinite;
      return;
    }
    if (is_black(e->weight)) return;
    if (kind_ == MapKind::Shadow)
      trace_shadow(*e, out);
    else
      trace_scatter(s, *e, out);
  }

 private:
  /// Appends a photon; false (and counted) if its power is not a finite non-negative colour.
  bool store(const SurfaceHit& hit, Vec3 wo, Color power, uint8_t flags, uint32_t specular,
             BatchOut& out) const {
    if (!is_finite(power) || min_component(power) < 0) {
      ++out.nonfinite;
      return false;
    }
    Photon ph;
    ph.position = hit.p;
    ph.power = power;
    ph.direction = Oct16::encode(wo);
    ph.set_normal(dot(wo, hit.ng) < 0 ? -hit.ns : hit.ns);
    ph.flags = flags;
    ph.specular_bounces = static_cast<uint8_t>(std::min<uint32_t>(specular, 255));
    out.photons.push_back(ph);
    if (record_hits_) out.hits.push_back({hit.prim, hit.bary.x, hit.bary.y});
    return true;
  }

  /// The flags of a photon stored at a D hit at `depth`.
  static uint8_t diffuse_flags(int depth, bool caustic) {
    return (depth == 1 ? photon_flags::kDirect : 0) | (caustic ? photon_flags::kCaustic : 0);
  }

  struct Bounce {
    Vec3 wi;
    Color weight;  // BSDF sample weight with the adjoint shading-normal correction
  };

  /// The BSDF's next direction at `hit` (bounce dimension `dim`); nothing when sampling fails or
  /// the direction crosses the geometric surface on the wrong side. The shading frame: two-sided
  /// BSDFs turn toward wo; glass keeps the geometric side.
  std::optional<Bounce> sample_bounce(Sampler& s, const SurfaceHit& hit, const Bsdf& b, Vec3 wo,
                                      uint32_t dim) const {
    Vec3 ng = hit.ng, ns = hit.ns;
    if (!b.has_transmission() && dot(wo, ng) < 0) {
      ng = -ng;
      ns = -ns;
    }
    const Frame frame(ns);
    auto bs = b.sample(frame.to_local(wo), s, dim, Transport::Importance);
    if (!bs || is_black(bs->weight)) return std::nullopt;
    const Vec3 wi = frame.to_world(bs->wi);
    if (!geometric_ok(wo, wi, ng, bs->transmission)) return std::nullopt;
    return Bounce{wi, bs->weight * shading_correction(wo, wi, ng, ns)};
  }

  /// The path power `beta` after a bounce of weight w, or nothing when the path ends there:
  /// below the fractional threshold, killed by Russian roulette, or not finite (counted).
  std::optional<Color> carried_power(Sampler& s, uint32_t dim, Color beta, Color w,
                                     float emitted_power, BatchOut& out) const {
    if (o_.termination == Termination::Fractional) {
      beta *= w;
      if (!(max_component(beta) >= o_.fractional_threshold * emitted_power)) {
        if (!is_finite(beta)) ++out.nonfinite;
        return std::nullopt;
      }
    } else {
      // Survival with the sampled weight: power stays constant on grey surfaces.
      if (!is_finite(w)) {
        ++out.nonfinite;
        return std::nullopt;
      }
      const auto factor = importance_roulette(w, [&] {
        s.seek(dim + dims::kRoulette);
        return s.next_1d();
      });
      if (!factor) return std::nullopt;
      beta *= *factor;
    }
    if (!is_finite(beta)) {
      ++out.nonfinite;
      return std::nullopt;
    }
    return beta;
  }

  /// Global and caustic maps: L (S|D)* with a photon at D hits.
  void trace_scatter(Sampler& s, const EmissionSample& e, BatchOut& out) const {
    const bool caustic_map = kind_ == MapKind::Caustic;
    Color beta = e.weight;
    const float emitted_power = max_component(beta);
    Ray ray = e.ray;
    uint32_t specular = 0;      // ideal specular bounces so far
    int delta_run = 0;          // ideal specular bounces in a row (specular_chain_ends)
    bool diffuse_seen = false;  // a D bounce happened before
    for (int depth = 1; depth <= o_.max_depth; ++depth) {
      ++out.rays;
      auto hit = scene_.intersect(ray);
      if (!hit) return;
      const Vec3 wo = -ray.d;
      const Bsdf b = scene_.bsdf(*hit);
      if (!b.is_delta()) {
        const bool caustic = specular > 0 && !diffuse_seen;
        if (caustic_map) {
          // L S+ D is stored; any D hit ends the path (it can never become L S+ D again).
          if (caustic) store(*hit, wo, beta, photon_flags::kCaustic, specular, out);
          return;
        }
        if (keeps(s, depth) && !store(*hit, wo, beta * (1 / store_probability_),
                                      diffuse_flags(depth, caustic), specular, out))
          return;
        diffuse_seen = true;
      }
      if (depth >= o_.max_depth) return;

      const uint32_t dim = dims::bounce(static_cast<uint32_t>(depth));
      const std::optional<Bounce> bounce = sample_bounce(s, *hit, b, wo, dim);
      if (!bounce) return;
      const std::optional<Color> next =
          carried_power(s, dim, beta, bounce->weight, emitted_power, out);
      if (!next) return;
      beta = *next;
      const Vec3 wi = bounce->wi;
      if (b.is_delta()) ++specular;
      if (specular_chain_ends(delta_run, b.is_delta())) return;
      ray = Scene::spawn(*hit, wi);
    }
  }

  /// Shadow map (Jensen 1995): the emitted ray's first hit is lit; every surface the same
  /// ray line crosses behind it is in shadow, with the same power.
  void trace_shadow(const EmissionSample& e, BatchOut& out) const {
    Ray ray = e.ray;
    for (int depth = 1; depth <= o_.max_depth; ++depth) {
      ++out.rays;
      auto hit = scene_.intersect(ray);
      if (!hit) return;
      if (!store(*hit, -ray.d, e.weight, depth == 1 ? photon_flags::kLit : photon_flags::kShadow, 0,
                 out))
        return;
      ray = Scene::spawn(*hit, ray.d);
    }
  }

  /// Whether the hit at `depth` stores its photon: always, unless the map thins its photons
  /// (set_store_probability), when the bounce's spare number decides.
  bool keeps(Sampler& s, int depth) const {
    if (!(store_probability_ < 1)) return true;
    s.seek(dims::bounce(static_cast<uint32_t>(depth)) + dims::kSpare);
    return s.next_1d() < store_probability_;
  }

  const Scene& scene_;
  const ShootOptions& o_;
  MapKind kind_;
  bool record_hits_;
  float store_probability_ = 1;

 public:
  /// Global map: each D hit stores its photon with probability p (power / p), so that long
  /// paths (albedo near 1) do not fill the map with the few, strongly correlated paths of its
  /// first wave. Set between waves only.
  void set_store_probability(float p) { store_probability_ = p; }
};

void record_stats(Stats& st, MapKind kind, const PhotonSet& set, uint64_t target, uint64_t rays,
                  uint64_t nonfinite) {
  const std::string k = std::string("photons.") + map_name(kind);
  const std::string l = std::string(map_name(kind)) + " map";
  st.add(k + ".target", static_cast<double>(target), "photons", l + " target");
  st.add(k + ".emitted", static_cast<double>(set.emitted), "photons", l + " emitted");
  st.add(k + ".stored", static_cast<double>(set.photons.size()), "photons", l + " stored");
  st.add(k + ".seconds", set.seconds, "s", l + " time");
  st.add(k + ".bytes", static_cast<double>(set.photons.size() * sizeof(Photon)), "bytes",
         l + " size");
  st.add(k + ".rays", static_cast<double>(rays), "rays", l + " rays traced");
  st.add(k + ".nonfinite", static_cast<double>(nonfinite), "photons", l + " non-finite skipped");
  if (set.emitted > 0 && set.seconds > 0)
    st.add(k + ".emitted_per_second", set.emitted / set.seconds, "photons/s", l + " emission rate");
  if (!set.note.empty()) st.add_text(k + ".note", set.note, l + " note");
  st.add_seconds(std::string("photons: ") + map_name(kind), set.seconds);
}

/// Photons a path stores on average, measured on kProbePaths paths of their own sequence (not
/// stored): long paths (albedo near 1) store hundreds, which thins the global map and sizes
/// the first wave.
constexpr uint32_t kProbePaths = 256;
double probe_photons_per_path(const Scene& scene, const ShootOptions& o, MapKind kind,
                              const PathTracer& tracer, uint64_t& rays) {
  std::unique_ptr<Sampler> s =
      make_sampler(o.sampler, splitmix64(map_seed(o.seed, kind) ^ 0x70726f6265ULL), kPhotonBatch);
  BatchOut out;
  for (uint32_t i = 0; i < kProbePaths; ++i) tracer.trace(*s, i, out);
  rays += out.rays;
  return static_cast<double>(out.photons.size()) / kProbePaths;
}

/// The global map's thinning: the share of D hits that store a photon, so that a path stores
/// max_stored_per_path on average (1: no thinning; the other maps never thin).
float store_probability_for(const ShootOptions& o, MapKind kind, double per_path) {
  if (kind == MapKind::Global && o.max_stored_per_path > 0 && per_path > o.max_stored_per_path)
    return static_cast<float>(o.max_stored_per_path / per_path);
  return 1;
}

/// Traces the paths of batches first .. first + wave - 1 (paths under `cap`), in parallel.
std::vector<BatchOut> trace_wave(const PathTracer& tracer, const Sampler& proto, uint64_t first,
                                 uint64_t wave, uint64_t cap) {
  std::vector<BatchOut> outs(wave);
  tbb::parallel_for(tbb::blocked_range<uint64_t>(0, wave, 1),
                    [&](const tbb::blocked_range<uint64_t>& r) {
                      std::unique_ptr<Sampler> sampler = proto.clone();
                      for (uint64_t b = r.begin(); b != r.end(); ++b) {
                        BatchOut& out = outs[b];
                        const uint64_t begin = (first + b) * kPhotonBatch,
                                       end = std::min(begin + kPhotonBatch, cap);
                        out.ends.reserve(end - begin);
                        for (uint64_t i = begin; i < end; ++i) {
                          tracer.trace(*sampler, i, out);
                          out.ends.push_back(out.photons.size());
                        }
                      }
                    });
  return outs;
}

/// How much of a batch a map holding `have` photons takes: all of it, or up to the first path
/// that completes the target.
struct BatchTake {
  uint64_t photons = 0, paths = 0;
  bool reached = false;
};
BatchTake batch_take(const BatchOut& out, uint64_t have, uint64_t target) {
  BatchTake take{out.photons.size(), out.ends.size(), false};
  if (have + take.photons >= target) {
    auto it = std::lower_bound(out.ends.begin(), out.ends.end(), target - have);
    take.paths = static_cast<uint64_t>(it - out.ends.begin()) + 1;
    take.photons = *it;
    take.reached = true;
  }
  return take;
}

/// Appends the first `take` photons (and hit records) of a batch to the map.
void append_photons(PhotonSet& set, const BatchOut& out, uint64_t take) {
  set.photons.insert(set.photons.end(), out.photons.begin(),
                     out.photons.begin() + static_cast<ptrdiff_t>(take));
  if (!out.hits.empty())
    set.hits.insert(set.hits.end(), out.hits.begin(),
                    out.hits.begin() + static_cast<ptrdiff_t>(take));
}

/// Next wave: enough batches for the rest of the target at the rate so far (+10%); twice the
/// last wave while nothing is stored.
uint64_t next_wave(double stored, uint64_t emitted, uint64_t target, uint64_t wave) {
  if (stored > 0) {
    const double rate = stored / emitted;  // photons per path
    const double need = 1.1 * (target - stored) / (rate * kPhotonBatch);
    return static_cast<uint64_t>(std::clamp(std::ceil(need), 1.0, 256.0));
  }
  return std::min<uint64_t>(2 * wave, 256);
}

/// Divides every photon's power by the emitted path count.
void scale_power(std::vector<Photon>& photons, uint64_t emitted) {
  if (emitted == 0) return;
  const float scale = static_cast<float>(1.0 / static_cast<double>(emitted));
  for (Photon& p : photons) p.power *= scale;
}

/// Why a map that did not reach its target stopped short.
std::string shortfall_note(const std::string& name, MapKind kind, uint64_t stored, uint64_t emitted,
                           uint64_t target, uint64_t cap, bool starved_early) {
  if (stored * 100 >= target)
    return name + ": " + format_count(stored) + " of " + format_count(target) +
           " photons stored: the emission cap of " + format_count(cap) + " was reached";
  std::string note = name + ": " + format_count(stored) + " photons stored from " +
                     format_count(emitted) + " emitted: " + starved_reason(kind);
  if (starved_early)
    note += " (stopped early: at this rate the cap of " + format_count(cap) +
            " emitted would store under 1% of " + format_count(target) + ")";
  return note;
}

PhotonSet shoot_map(const Scene& scene, const ShootOptions& o, MapKind kind, uint64_t target,
                    Stats& stats) {
  PhotonSet set;
  if (target == 0) return set;
  Timer timer;
  const std::string name = std::string(map_name(kind)) + " map";
  uint64_t rays = 0, nonfinite = 0;
  if (scene.lights().empty()) {
    set.note = name + ": no photons: the scene has no light with non-zero power";
    set.seconds = timer.seconds();
    record_stats(stats, kind, set, target, rays, nonfinite);
    return set;
  }
  const uint64_t cap = o.max_emitted ? o.max_emitted : 64 * target;
  const uint64_t total_batches = (cap + kPhotonBatch - 1) / kPhotonBatch;
  std::unique_ptr<Sampler> proto = make_sampler(o.sampler, map_seed(o.seed, kind), kPhotonBatch);
  PathTracer tracer(scene, o, kind);
  Progress progress(std::string("photons: ") + map_name(kind), static_cast<double>(target),
                    o.quiet);

  uint64_t next_batch = 0, emitted = 0;
  // The probe sets the global map's thinning and sizes the first wave.
  const double per_path = probe_photons_per_path(scene, o, kind, tracer, rays);
  const float store_probability = store_probability_for(o, kind, per_path);
  if (store_probability < 1) tracer.set_store_probability(store_probability);
  bool reached = false, starved_early = false;
  // Wave sizes depend only on what earlier waves stored (never on the thread count), and the
  // stop is at a path, not at a wave boundary: the result is the same for any grouping.
  const double stored_per_path = std::max(per_path * store_probability, 0.25);
  uint64_t wave = static_cast<uint64_t>(std::clamp(
      std::ceil(1.1 * static_cast<double>(target) / (stored_per_path * kPhotonBatch)), 1.0, 4.0));
  while (next_batch < total_batches) {
    wave = std::min(wave, total_batches - next_batch);
    const uint64_t first = next_batch;
    std::vector<BatchOut> outs = trace_wave(tracer, *proto, first, wave, cap);
    // Merge in batch order, stopping after the first path that completes the target.
    for (uint64_t b = 0; b < wave && !reached; ++b) {
      const BatchOut& out = outs[b];
      rays += out.rays;
      nonfinite += out.nonfinite;
      const BatchTake take = batch_take(out, set.photons.size(), target);
      reached = take.reached;
      append_photons(set, out, take.photons);
      emitted = (first + b) * kPhotonBatch + take.paths;
      progress.add(static_cast<double>(take.photons));
    }
    outs.clear();
    next_batch += wave;
    if (reached || next_batch >= total_batches) break;

    // Starved: even the whole budget would, at this rate, store under 1% of the target.
    const double stored = static_cast<double>(set.photons.size());
    if (emitted * 16 >= cap && stored * (static_cast<double>(cap) / emitted) < 0.01 * target) {
      starved_early = true;
      break;
    }
    wave = next_wave(stored, emitted, target, wave);
  }
  progress.finish();

  set.emitted = emitted;
  scale_power(set.photons, emitted);
  if (!reached)
    set.note = shortfall_note(name, kind, set.photons.size(), emitted, target, cap, starved_early);
  set.seconds = timer.seconds();
  record_stats(stats, kind, set, target, rays, nonfinite);
  if (store_probability < 1)
    stats.add(std::string("photons.") + map_name(kind) + ".store_probability", store_probability,
              "", std::string(map_name(kind)) + " map: photons kept per D hit (thinning)");
  return set;
}

void validate(const ShootOptions& o) {
  for (uint64_t t : {o.global_photons, o.caustic_photons, o.shadow_photons})
    if (t > kMaxPhotonTarget)
      throw std::invalid_argument("photon target " + std::to_string(t) + " exceeds " +
                                  std::to_string(kMaxPhotonTarget));
  if (o.max_emitted > kMaxEmitted)
    throw std::invalid_argument("max_emitted " + std::to_string(o.max_emitted) + " exceeds " +
                                std::to_string(kMaxEmitted));
  if (o.max_depth < 1) throw std::invalid_argument("max_depth must be at least 1");
  if (!(o.max_stored_per_path >= 0) || !std::isfinite(o.max_stored_per_path))
    throw std::invalid_argument("max_stored_per_path must be finite and >= 0");
  if (!(o.fractional_threshold > 0 && o.fractional_threshold < 1))
    throw std::invalid_argument("fractional_threshold must lie in (0, 1)");
  sampler_kind_name(o.sampler);  // throws for an invalid kind
}

}  // namespace

ShootResult shoot_photons(const Scene& scene, const ShootOptions& options) {
  validate(options);
  ShootResult r;
  r.global = shoot_map(scene, options, MapKind::Global, options.global_photons, r.stats);
  r.caustic = shoot_map(scene, options, MapKind::Caustic, options.caustic_photons, r.stats);
  r.shadow = shoot_map(scene, options, MapKind::Shadow, options.shadow_photons, r.stats);
  r.stats.add("photons.bytes_per_photon", sizeof(Photon), "bytes", "bytes per photon");
  return r;
}

}  // namespace caustic
