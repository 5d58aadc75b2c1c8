#include "passes/analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <tuple>

#include "core/rng.h"
#include "passes/options.h"
#include "photon/photon_map.h"
#include "photon/shadow_vote.h"
#include "photon/shoot.h"

namespace caustic {
namespace {

constexpr int kMaxEyeChain = 16;  // S bounces a pilot eye ray follows before it gives up

// The shadow-map cost model (docs/analysis.md): microseconds per occlusion ray against the
// BVH of T triangles, and per shadow-photon vote (k nearest of N photons), on one core of
// the reference machine, fitted to bench/bench_analysis's measurements (votes grow faster
// than log N once the map outgrows the caches). A model, not a timer, so that decisions
// (and images) do not change from run to run.
double modelled_ray_us(size_t triangles) {
  return 0.1 + 0.004 * std::log2(std::max<double>(2.0, triangles));
}
double modelled_vote_us(uint64_t photons, uint32_t k) {
  return (1.0 + 0.005 * std::sqrt(static_cast<double>(photons))) * (1.0 + k / 32.0);
}

/// A D surface point the pilot camera sees, directly or through S surfaces.
struct VisiblePoint {
  Vec3 p, n;     // n faces the eye
  float radius;  // one pilot pixel's footprint on the surface
  bool via_specular = false;
  bool lambertian_lit = false;
};

std::string percent(double part, double whole) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f%%", whole > 0 ? 100.0 * part / whole : 0.0);
  return b;
}

const char* light_kind_name(LightKind k) {
  switch (k) {
    case LightKind::Area:
      return "area";
    case LightKind::Point:
      return "point";
    case LightKind::Spot:
      return "spot";
    case LightKind::Directional:
      return "directional";
    case LightKind::Environment:
      return "environment";
  }
  return "?";
}

const char* material_kind_name(size_t k) {
  static const char* names[] = {"Lambertian (D)", "mirror (S)", "dielectric (S)",
                                "glossy (D, GGX)"};
  return k < 4 ? names[k] : "?";
}

Inventory take_inventory(const Scene& scene) {
  const SceneData& d = scene.data();
  Inventory inv;
  inv.vertices = d.positions.size();
  inv.triangles = scene.triangles().size();
  inv.materials = d.materials.size();
  for (const Material& m : d.materials) {
    ++inv.materials_by_kind[static_cast<size_t>(m.kind)];
    if (m.is_emissive()) ++inv.emissive_materials;
    if (!m.is_specular() && is_black(m.base_color)) ++inv.black_diffuse_materials;
  }
  for (const TriangleData& t : scene.triangles())
    ++inv.triangles_by_kind[static_cast<size_t>(d.materials[t.material].kind)];
  for (const Light& l : scene.lights().lights()) {
    auto it = std::find_if(inv.lights.begin(), inv.lights.end(),
                           [&](const auto& g) { return g.kind == l.kind; });
    if (it == inv.lights.end()) {
      inv.lights.push_back({l.kind, 0, {}});
      it = inv.lights.end() - 1;
    }
    ++it->count;
    it->power += l.power;
    inv.total_power += l.power;
  }
  inv.bounds = scene.bounds();
  inv.cameras = d.cameras.size();
  return inv;
}

class Analyser {
 public:
  Analyser(const Scene& scene, const PerspectiveCamera& camera, const AnalysisOptions& o)
      : scene_(scene), camera_(camera), o_(o) {
    const float diag = length(scene.bounds().extent());
    diagonal_ = std::isfinite(diag) && diag > 0 ? diag : 1.0f;
    max_radius_ = o.max_radius > 0 ? o.max_radius : default_search_radius(scene.bounds());
  }

  SceneAnalysis run() {
    Timer timer;
    SceneAnalysis a;
    a.inventory = take_inventory(scene_);
    material_facts(a);
    eye_pilot(a.pilot);
    photon_pilot(a);
    shadow_model(a);
    a.specular_seen = a.pilot.eye_specular_first > 0;
    a.lambertian_seen = a.pilot.eye_lambertian_lit > 0;
    a.glossy_seen = a.pilot.eye_glossy > 0;
    a.caustics_seen = a.pilot.caustic_seen_any > 0;
    a.indirect_seen = a.pilot.indirect_seen_any > 0;
    a.pilot.seconds = timer.seconds();
    classify(a);
    return a;
  }

 private:
  void material_facts(SceneAnalysis& a) const {
    const SceneData& d = scene_.data();
    for (const TriangleData& t : scene_.triangles()) {
      const Material& m = d.materials[t.material];
      if (m.is_specular())
        a.specular_surfaces = true;
      else if (!is_black(m.base_color))
        a.diffuse_surfaces = true;
      if (m.kind == MaterialKind::Glossy) a.glossy_surfaces = true;
    }
  }

  bool eye_specular(const Bsdf& b) const {
    return b.is_delta() ||
           (b.kind == MaterialKind::Glossy && b.alpha < o_.glossy_roughness * o_.glossy_roughness);
  }

  /// Pilot camera rays on a coarse grid with the camera's aspect, one jittered ray per cell,
  /// followed through S surfaces (one sampled branch) to their first D hit.
  void eye_pilot(PilotFigures& f) {
    const double aspect = static_cast<double>(camera_.width()) / camera_.height();
    const int pw = std::max(1, static_cast<int>(std::lround(std::sqrt(o_.eye_rays * aspect))));
    const int ph =
        std::max(1, static_cast<int>(std::lround(o_.eye_rays / static_cast<double>(pw))));
    // World size of one pilot cell per metre from the camera.
    const float cell_angle = 2 * std::tan(0.5f * camera_.camera().yfov) / static_cast<float>(ph);
    Pcg32 rng(hash_combine(o_.seed, 0x70696c6f74ULL));  // "pilot"
    for (int py = 0; py < ph; ++py)
      for (int px = 0; px < pw; ++px) {
        Vec2 u = rng.next_2d();
        Vec2 raster{(px + u.x) * camera_.width() / static_cast<float>(pw),
                    (py + u.y) * camera_.height() / static_cast<float>(ph)};
        ++f.eye_rays;
        trace_eye(camera_.generate(raster), cell_angle, rng, f);
      }
  }

  /// Follows one pilot eye ray through S surfaces to its first D hit (a visible point), an
  /// emitter or the background.
  void trace_eye(Ray ray, float cell_angle, Pcg32& rng, PilotFigures& f) {
    float travelled = 0;
    for (int depth = 0; depth < std::min(o_.max_depth, kMaxEyeChain); ++depth) {
      auto hit = scene_.intersect(ray);
      if (!hit) {
        count_miss(depth, f);
        return;
      }
      travelled += hit->t;
      const Vec3 wo = -ray.d;
      if (!is_black(scene_.emitted(*hit, wo))) count_emitter(depth, f);
      const Bsdf b = scene_.bsdf(*hit);
      Vec3 ng = hit->ng, ns = hit->ns;
      if (!b.has_transmission() && dot(wo, ng) < 0) {
        ng = -ng;
        ns = -ns;
      }
      if (!eye_specular(b)) {
        add_visible(visible_point(hit->p, ns, wo, b, travelled * cell_angle, depth), b, f);
        return;
      }
      if (depth == 0) ++f.eye_specular_first;
      std::optional<Ray> next = specular_bounce(*hit, b, wo, ng, ns, rng);
      if (!next) return;
      ray = *next;
    }
  }

  static void count_emitter(int depth, PilotFigures& f) {
    ++(depth == 0 ? f.eye_emitter : f.eye_emitter_via_specular);
  }

  void count_miss(int depth, PilotFigures& f) const {
    if (is_black(scene_.background()))
      ++f.eye_background;
    else
      count_emitter(depth, f);
  }

  /// The D point at p (shading normal ns, seen from wo after `depth` S bounces), with the
  /// footprint of one pilot pixel: `footprint` (the distance travelled times the cell's angle)
  /// over the cosine of the view, at least 1e-4 and at most 5 % of the scene's diagonal (a
  /// 179-degree view has footprints of metres, which would make every photon "seen").
  VisiblePoint visible_point(Vec3 p, Vec3 ns, Vec3 wo, const Bsdf& b, float footprint,
                             int depth) const {
    VisiblePoint v;
    v.p = p;
    v.n = dot(wo, ns) >= 0 ? ns : -ns;
    const float cos_view = std::max(std::fabs(dot(wo, v.n)), 0.2f);
    v.radius = std::clamp(footprint / cos_view, 1e-4f * diagonal_,
                          kDefaultSearchRadiusFraction * diagonal_);
    v.via_specular = depth > 0;
    v.lambertian_lit = b.kind == MaterialKind::Lambertian && !is_black(b.color);
    return v;
  }

  void add_visible(const VisiblePoint& v, const Bsdf& b, PilotFigures& f) {
    ++(v.via_specular ? f.eye_diffuse_via_specular : f.eye_diffuse);
    if (v.lambertian_lit) ++f.eye_lambertian_lit;
    if (b.kind == MaterialKind::Glossy) ++f.eye_glossy;
    visible_.push_back(v);
  }

  /// The eye ray's continuation at an S surface (one sampled branch), or nothing when the
  /// sample fails or leaves through the wrong side.
  static std::optional<Ray> specular_bounce(const SurfaceHit& hit, const Bsdf& b, Vec3 wo, Vec3 ng,
                                            Vec3 ns, Pcg32& rng) {
    const Frame frame(ns);
    float u_lobe = rng.next_float();
    Vec2 u = rng.next_2d();
    auto bs = b.sample(frame.to_local(wo), u_lobe, u, Transport::Radiance);
    if (!bs || is_black(bs->weight)) return std::nullopt;
    const Vec3 wi = frame.to_world(bs->wi);
    if (!geometric_ok(wo, wi, ng, bs->transmission)) return std::nullopt;
    return Scene::spawn(hit, wi);
  }

  ShootOptions pilot_shoot_options() const {
    ShootOptions so;
    so.max_emitted = o_.max_emitted;
    so.max_depth = o_.max_depth;
    so.seed = hash_combine(o_.seed, 0x70686f746f6eULL);  // "photon": not the render's sequence
    so.quiet = true;
    return so;
  }

  /// Pilot photons in the global and caustic maps' classes; each counts as seen when it lies
  /// within a visible point's footprint, on a surface facing the same way, arriving from the
  /// side the eye sees.
  void photon_pilot(SceneAnalysis& a) {
    PilotFigures& f = a.pilot;
    ShootOptions so = pilot_shoot_options();
    so.global_photons = a.diffuse_surfaces || a.specular_surfaces ? o_.global_photons : 0;
    so.caustic_photons = a.specular_surfaces && a.diffuse_surfaces ? o_.caustic_photons : 0;
    if (scene_.lights().empty()) so.global_photons = so.caustic_photons = 0;
    ShootResult shot = shoot_photons(scene_, so);
    f.global_emitted = shot.global.emitted;
    f.global_stored = shot.global.photons.size();
    f.caustic_emitted = shot.caustic.emitted;
    f.caustic_stored = shot.caustic.photons.size();

    if (visible_.empty()) return;
    const PhotonMap global(std::move(shot.global.photons)),
        caustic(std::move(shot.caustic.photons));
    auto tally = [](uint8_t seen, uint64_t& directly, uint64_t& via_s, uint64_t& any) {
      if (seen & 1) ++directly;
      if (seen & 2) ++via_s;
      if (seen) ++any;
    };
    std::vector<uint8_t> seen = photons_seen(global);
    for (size_t i = 0; i < global.size(); ++i) {
      const uint8_t flags = global[i].flags;
      if (flags & photon_flags::kDirect) {
        ++f.direct_stored;
        tally(seen[i], f.direct_seen, f.direct_seen_via_specular, f.direct_seen_any);
      } else if (!(flags & photon_flags::kCaustic)) {
        ++f.indirect_stored;
        tally(seen[i], f.indirect_seen, f.indirect_seen_via_specular, f.indirect_seen_any);
      }
    }
    seen = photons_seen(caustic);
    for (size_t i = 0; i < caustic.size(); ++i)
      tally(seen[i], f.caustic_seen, f.caustic_seen_via_specular, f.caustic_seen_any);
  }

  /// Per photon of `map`: bit 0 if it lies in the footprint of a point the camera sees
  /// directly, bit 1 if of one seen through S surfaces.
  std::vector<uint8_t> photons_seen(const PhotonMap& map) const {
    std::vector<uint8_t> seen(map.size(), 0);
    if (map.empty()) return seen;
    PhotonQuery q;
    for (const VisiblePoint& v : visible_) {
      for (const Neighbor& nb : q.radius(map, v.p, v.radius)) {
        const Photon& ph = map[nb.index];
        if (!(dot(ph.direction.decode_unnormalized(), v.n) > 0)) continue;
        if (!(std::fabs(dot(ph.surface_normal(), v.n)) >= 0.9f)) continue;
        seen[nb.index] |= v.via_specular ? 2 : 1;
      }
    }
    return seen;
  }

  /// How often a shadow-photon vote would replace a shadow ray at the points the camera
  /// sees, and what that would save under the cost model.
  void shadow_model(SceneAnalysis& a) {
    PilotFigures& f = a.pilot;
    f.shadow_ray_cost_us = modelled_ray_us(scene_.triangles().size());
    f.shadow_vote_cost_us = modelled_vote_us(o_.shadow_map_photons, o_.shadow_k);
    if (scene_.lights().empty() || visible_.empty() || !a.diffuse_surfaces) {
      a.shadow_map_saving_us = -f.shadow_vote_cost_us;
      return;
    }
    ShootOptions so = pilot_shoot_options();
    so.shadow_photons = o_.shadow_photons;
    ShootResult shot = shoot_photons(scene_, so);
    f.shadow_emitted = shot.shadow.emitted;
    f.shadow_stored = shot.shadow.photons.size();
    // The pilot map is sparser than the real one by `scale`; its search radius grows by
    // sqrt(scale) so that a vote sees about as many photons as the real map's would.
    const double scale = std::max(
        1.0, static_cast<double>(o_.shadow_map_photons) / std::max<uint64_t>(1, f.shadow_stored));
    const float radius = max_radius_ * static_cast<float>(std::sqrt(scale));
    PhotonMap map(std::move(shot.shadow.photons));
    for (const VisiblePoint& v : visible_) {
      ++f.shadow_points;
      ShadowVote vote = shadow_vote(map, v.p, v.n, o_.shadow_k, radius);
      if (vote != ShadowVote::Undecided) ++f.shadow_unanimous;
    }
    const double unanimous =
        f.shadow_points ? static_cast<double>(f.shadow_unanimous) / f.shadow_points : 0.0;
    a.shadow_map_saving_us = unanimous * f.shadow_ray_cost_us - f.shadow_vote_cost_us;
  }

  void classify(SceneAnalysis& a) const {
    const PilotFigures& f = a.pilot;
    const std::string eye =
        " of " + std::to_string(f.eye_rays) + " pilot eye rays";  // "N of M pilot eye rays ..."
    auto add = [&](std::string notation, std::string meaning, bool present, std::string evidence) {
      a.classes.push_back({std::move(notation), std::move(meaning), present, std::move(evidence)});
    };
    add("L E", "emitters seen directly", f.eye_emitter > 0,
        std::to_string(f.eye_emitter) + eye + " see an emitter");
    if (!a.specular_surfaces)
      add("L S+ E", "emitters seen through specular surfaces", false, "no ideal specular surface");
    else
      add("L S+ E", "emitters seen through specular surfaces", f.eye_emitter_via_specular > 0,
          std::to_string(f.eye_emitter_via_specular) + eye + " reach an emitter through S");
    auto photons_seen = [&](uint64_t n, const char* kind, uint64_t stored, const char* where) {
      return std::to_string(n) + " of " + std::to_string(stored) + " pilot " + kind +
             " photons land on surfaces the camera sees " + where;
    };
    add("L D E", "direct light on diffuse surfaces", f.direct_seen > 0,
        photons_seen(f.direct_seen, "direct", f.direct_stored, "directly"));
    add("L (S|D)* D D E", "indirect light on diffuse surfaces (L D+ E and beyond)",
        f.indirect_seen > 0,
        photons_seen(f.indirect_seen, "indirect", f.indirect_stored, "directly"));
    if (!a.specular_surfaces) {
      add("L S+ D E", "caustics", false, "no ideal specular surface");
      add("L D S+ E", "diffuse surfaces seen through specular ones", false,
          "no ideal specular surface");
      add("L S+ D S+ E", "caustics seen through specular surfaces", false,
          "no ideal specular surface");
      return;
    }
    if (!a.diffuse_surfaces) {
      add("L S+ D E", "caustics", false, "no diffuse surface with a non-black colour");
    } else {
      add("L S+ D E", "caustics", f.caustic_seen > 0,
          photons_seen(f.caustic_seen, "caustic", f.caustic_stored, "directly"));
    }
    add("L D S+ E", "diffuse surfaces seen through specular ones",
        f.direct_seen_via_specular + f.indirect_seen_via_specular > 0,
        std::to_string(f.eye_diffuse_via_specular) + eye + " reach a diffuse surface through S");
    add("L S+ D S+ E", "caustics seen through specular surfaces", f.caustic_seen_via_specular > 0,
        photons_seen(f.caustic_seen_via_specular, "caustic", f.caustic_stored, "through S"));
  }

  const Scene& scene_;
  const PerspectiveCamera& camera_;
  const AnalysisOptions& o_;
  float diagonal_ = 1, max_radius_ = 0;
  std::vector<VisiblePoint> visible_;
};

}  // namespace

void AnalysisOptions::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("scene analysis: " + m); };
  if (eye_rays < 1 || eye_rays > (1u << 24)) fail("pilot eye rays must be in 1..2^24");
  if (global_photons > (1u << 24) || caustic_photons > (1u << 24) || shadow_photons > (1u << 24))
    fail("pilot photons must be in 0..2^24");
  if (max_emitted < 1 || max_emitted > kMaxEmitted) fail("pilot emission cap out of range");
  if (!(glossy_roughness >= 0 && glossy_roughness <= 1))
    fail("glossy roughness threshold must be in [0, 1]");
  if (max_depth < 1) fail("max depth must be >= 1");
  if (shadow_k < 1 || shadow_k > 64) fail("shadow k must be in 1..64");
  if (!(max_radius >= 0) || !std::isfinite(max_radius)) fail("max radius must be finite and >= 0");
}

SceneAnalysis analyse_scene(const Scene& scene, const PerspectiveCamera& camera,
                            const AnalysisOptions& options) {
  options.validate();
  return Analyser(scene, camera, options).run();
}

Mode parse_mode(std::string_view text) {
  if (text == "auto") return Mode::Auto;
  if (text == "on") return Mode::On;
  if (text == "off") return Mode::Off;
  throw std::invalid_argument("expected auto, on or off, got '" + std::string(text) + "'");
}

std::string_view mode_name(Mode m) {
  switch (m) {
    case Mode::Auto:
      return "auto";
    case Mode::On:
      return "on";
    case Mode::Off:
      return "off";
  }
  return "?";
}

std::string Decision::line() const {
  return name + ": " + (run ? "runs" : "skipped") + ", " + reason +
         (mode == Mode::Auto ? "" : " (--" + std::string(mode_name(mode)) + ")");
}

namespace {

/// Pilot photons of any class that land where the camera sees (directly or through S).
uint64_t seen_total(const PilotFigures& f) {
  return f.direct_seen_any + f.indirect_seen_any + f.caustic_seen_any;
}

/// The rule for skipping a photon map (docs/analysis.md): an effect is skipped only when none
/// of at least kEvidencePhotons pilot photons landing where the camera sees belongs to it.
/// Its share of the light arriving there is then below 3 / kEvidencePhotons = 1 % with 95 %
/// confidence (the rule of three for a binomial count of 0). With fewer photons in view (a
/// narrow field of view, a camera far away) the pilot cannot tell, and the map is kept.
constexpr uint64_t kEvidencePhotons = 300;
bool enough_evidence(const PilotFigures& f) { return seen_total(f) >= kEvidencePhotons; }

std::string thin_evidence(const PilotFigures& f, const char* kind) {
  return "kept on thin evidence: no " + std::string(kind) +
         " pilot photon landed where the camera "
         "sees, but only " +
         std::to_string(seen_total(f)) + " pilot photons of any kind did (" +
         std::to_string(kEvidencePhotons) + " are needed to rule it out)";
}

}  // namespace

namespace {

using Verdict = std::pair<bool, std::string>;  // runs, and why

/// One map's or pass's decision: skipped when the method does not use it, as forced by an
/// `on` or `off` mode, and by the rule `automatic` (called only then) for `auto`.
template <class Rule>
Decision decision(const char* name, Mode mode, bool used_by_method, const std::string& method,
                  Rule automatic) {
  Decision d;
  d.name = name;
  d.mode = mode;
  if (!used_by_method) {
    d.run = false;
    d.reason = "not used by method " + method;
  } else if (mode == Mode::On) {
    d.run = true;
    d.reason = "forced on";
  } else if (mode == Mode::Off) {
    d.run = false;
    d.reason = "forced off";
  } else {
    std::tie(d.run, d.reason) = automatic();
  }
  return d;
}

/// A rule on the analysis, for `auto`; without an analysis (a caller that skipped it) the map
/// is kept: never silently lose light.
template <class Rule>
auto guarded(const SceneAnalysis* a, Rule rule) {
  return [=]() -> Verdict { return a ? rule(*a) : Verdict{true, "no scene analysis ran"}; };
}

Verdict caustic_map_rule(const SceneAnalysis& a) {
  if (!a.specular_surfaces) return {false, "scene has no ideal specular surface"};
  if (!a.diffuse_surfaces) return {false, "scene has no diffuse surface to receive caustics"};
  if (!a.caustics_seen && !enough_evidence(a.pilot))
    return {true, thin_evidence(a.pilot, "caustic")};
  if (!a.caustics_seen)
    return {false, "no L S+ D path reaches a visible surface (0 of " +
                       std::to_string(a.pilot.caustic_stored) +
                       " pilot caustic photons land where the camera sees, while " +
                       std::to_string(seen_total(a.pilot)) +
                       " pilot photons do: below 1 % of the light there, at 95 % confidence)"};
  return {true, std::to_string(a.pilot.caustic_seen_any) + " of " +
                    std::to_string(a.pilot.caustic_stored) +
                    " pilot caustic photons land where the camera sees"};
}

Verdict global_map_rule(const SceneAnalysis& a) {
  if (!a.diffuse_surfaces)
    return {false, "scene has no diffuse surface with a non-black colour (no indirect pass)"};
  if (!a.indirect_seen && !enough_evidence(a.pilot))
    return {true, thin_evidence(a.pilot, "indirect")};
  if (!a.indirect_seen)
    return {false, "no L D D path reaches a visible surface (0 of " +
                       std::to_string(a.pilot.indirect_stored) +
                       " pilot photons with a diffuse bounce before land where the camera "
                       "sees, while " +
                       std::to_string(seen_total(a.pilot)) +
                       " pilot photons do: below 1 % of the light there, at 95 % confidence; "
                       "no indirect pass)"};
  return {true, std::to_string(a.pilot.indirect_seen_any) + " of " +
                    std::to_string(a.pilot.indirect_stored) +
                    " pilot indirect photons land where the camera sees"};
}

Verdict shadow_map_rule(const SceneAnalysis& a) {
  char b[200];
  const PilotFigures& f = a.pilot;
  std::snprintf(
      b, sizeof b,
      "votes unanimous at %s of visible points; modelled %.3f us per vote vs %.3f us per "
      "shadow ray",
      percent(static_cast<double>(f.shadow_unanimous), static_cast<double>(f.shadow_points))
          .c_str(),
      f.shadow_vote_cost_us, f.shadow_ray_cost_us);
  if (a.shadow_map_saving_us > 0) return {true, std::string("it saves shadow-ray time: ") + b};
  return {false, std::string("it would not save shadow-ray time: ") + b};
}

Verdict irradiance_cache_rule(const SceneAnalysis& a, bool global_map_runs) {
  if (!global_map_runs) return {false, "no indirect pass (global map skipped)"};
  if (!a.lambertian_seen) return {false, "the camera sees no non-black Lambertian surface"};
  return {true, std::to_string(a.pilot.eye_lambertian_lit) + " of " +
                    std::to_string(a.pilot.eye_rays) +
                    " pilot eye rays end on non-black Lambertian surfaces"};
}

Verdict lightmaps_rule(const MethodNeeds& needs) {
  if (needs.lightmaps) return {true, "method " + needs.method + " reads them"};
  return {false, "method " + needs.method + " does not read them"};
}

Verdict specular_recursion_rule(const SceneAnalysis& a) {
  if (!a.specular_surfaces && !a.glossy_surfaces)
    return {false, "scene has no specular or glossy surface"};
  if (!a.specular_seen)
    return {false, "no pilot eye ray of " + std::to_string(a.pilot.eye_rays) +
                       " hit an S (or near-S glossy) surface first"};
  return {true, std::to_string(a.pilot.eye_specular_first) + " of " +
                    std::to_string(a.pilot.eye_rays) +
                    " pilot eye rays hit a specular surface first"};
}

}  // namespace

Decisions decide(const std::optional<SceneAnalysis>& analysis, const MapModes& modes,
                 const MethodNeeds& needs) {
  const SceneAnalysis* a = analysis ? &*analysis : nullptr;
  const bool maps = needs.photon_maps;
  const std::string& m = needs.method;
  Decisions d;
  d.caustic_map = decision("caustic map", modes.caustic_map, maps, m, guarded(a, caustic_map_rule));
  d.global_map = decision("global map", modes.global_map, maps, m, guarded(a, global_map_rule));
  d.shadow_map = decision("shadow map", modes.shadow_map, maps, m, guarded(a, shadow_map_rule));
  const bool global_map_runs = d.global_map.run;
  d.irradiance_cache = decision("irradiance cache", modes.irradiance_cache, needs.irradiance_cache,
                                m, guarded(a, [=](const SceneAnalysis& s) {
                                  return irradiance_cache_rule(s, global_map_runs);
                                }));
  d.lightmaps = decision("lightmaps", modes.lightmaps, needs.photon_maps, m,
                         [&] { return lightmaps_rule(needs); });
  d.specular_recursion =
      decision("specular recursion", Mode::Auto, maps, m, guarded(a, specular_recursion_rule));
  return d;
}

void add_analysis_stats(Stats& stats, const SceneAnalysis& a) {
  const PilotFigures& f = a.pilot;
  stats.add_seconds("analysis", f.seconds);
  stats.add("analysis.eye_rays", static_cast<double>(f.eye_rays), "rays",
            "analysis: pilot eye rays");
  stats.add("analysis.photons_emitted",
            static_cast<double>(f.global_emitted + f.caustic_emitted + f.shadow_emitted), "photons",
            "analysis: pilot photons emitted");
  for (const PathClass& c : a.classes)
    stats.add_text("analysis.class." + c.notation,
                   std::string(c.present ? "present" : "absent") + ": " + c.evidence, c.notation);
}

void add_decision_stats(Stats& stats, const Decisions& decisions) {
  for (const Decision* d : decisions.all()) {
    std::string key = d->name;
    std::replace(key.begin(), key.end(), ' ', '_');
    stats.add_text("decision." + key, std::string(d->run ? "runs" : "skipped") + ", " + d->reason,
                   d->name);
    stats.add("decision." + key + ".run", d->run ? 1 : 0, "",
              d->name + " ran (1) or was skipped (0)");
  }
}

std::string format_inventory(const Inventory& inv, const std::string& source) {
  std::string s;
  char b[512];
  s += "scene: " + source + "\n";
  std::snprintf(b, sizeof b, "  geometry: %zu triangles, %zu vertices, %zu camera%s\n",
                inv.triangles, inv.vertices, inv.cameras, inv.cameras == 1 ? "" : "s");
  s += b;
  const Vec3 e = inv.bounds.extent();
  std::snprintf(b, sizeof b,
                "  bounds: (%.4g, %.4g, %.4g) .. (%.4g, %.4g, %.4g) m, diagonal %.4g m\n",
                inv.bounds.lo.x, inv.bounds.lo.y, inv.bounds.lo.z, inv.bounds.hi.x, inv.bounds.hi.y,
                inv.bounds.hi.z, length(e));
  s += b;
  std::snprintf(b, sizeof b, "  materials: %zu (%zu emissive, %zu diffuse with a black colour)\n",
                inv.materials, inv.emissive_materials, inv.black_diffuse_materials);
  s += b;
  for (size_t k = 0; k < 4; ++k) {
    std::snprintf(b, sizeof b, "    %-18s %zu material%s, %zu triangles\n", material_kind_name(k),
                  inv.materials_by_kind[k], inv.materials_by_kind[k] == 1 ? "" : "s",
                  inv.triangles_by_kind[k]);
    s += b;
  }
  std::snprintf(b, sizeof b, "  lights: total power %.4g W (RGB %.4g %.4g %.4g W)\n",
                average(inv.total_power), inv.total_power.x, inv.total_power.y, inv.total_power.z);
  s += b;
  if (inv.lights.empty()) s += "    none of non-zero power\n";
  for (const auto& g : inv.lights) {
    std::snprintf(b, sizeof b, "    %-12s %zu%s, %.4g W\n", light_kind_name(g.kind), g.count,
                  g.kind == LightKind::Area ? " emissive triangles" : "", average(g.power));
    s += b;
  }
  return s;
}

std::string format_analysis(const SceneAnalysis& a) {
  const PilotFigures& f = a.pilot;
  std::string s;
  char b[512];
  std::snprintf(b, sizeof b,
                "pilot: %llu eye rays; photons emitted/stored: global %llu/%llu, caustic "
                "%llu/%llu, shadow %llu/%llu; "
                "%.3f s\n",
                (unsigned long long)f.eye_rays, (unsigned long long)f.global_emitted,
                (unsigned long long)f.global_stored, (unsigned long long)f.caustic_emitted,
                (unsigned long long)f.caustic_stored, (unsigned long long)f.shadow_emitted,
                (unsigned long long)f.shadow_stored, f.seconds);
  s += b;
  std::snprintf(
      b, sizeof b,
      "  eye rays: %s leave the scene, %s see an emitter, %s hit S first, %s end on D directly, %s "
      "through S\n",
      percent(f.eye_background, f.eye_rays).c_str(), percent(f.eye_emitter, f.eye_rays).c_str(),
      percent(f.eye_specular_first, f.eye_rays).c_str(), percent(f.eye_diffuse, f.eye_rays).c_str(),
      percent(f.eye_diffuse_via_specular, f.eye_rays).c_str());
  s += b;
  s += "light path classes the camera sees (Heckbert; S = ideal mirror or glass, D = everything "
       "else):\n";
  for (const PathClass& c : a.classes) {
    std::snprintf(b, sizeof b, "  %-16s %-8s %s: %s\n", c.notation.c_str(),
                  c.present ? "present" : "absent", c.meaning.c_str(), c.evidence.c_str());
    s += b;
  }
  if (a.glossy_surfaces)
    s += std::string(
             "  glossy surfaces present (D; the eye follows those below the roughness threshold "
             "like S)") +
         (a.glossy_seen ? ", seen by the camera\n" : ", not seen by the camera\n");
  else
    s += "  no glossy surfaces\n";
  return s;
}

}  // namespace caustic
