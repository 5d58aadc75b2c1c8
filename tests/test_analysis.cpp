// The scene analysis and the auto|on|off plan: which path classes a scene produces, what
// `auto` skips, and that skipping loses no light (statistical comparisons against `on`).
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "passes/plan.h"
#include "render_util.h"
#include "scene_builder.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr double kAlpha =
    0.01;  // significance of each statistical comparison (Sidak over channels)

AnalysisOptions quick_options(uint64_t seed = 0) {
  AnalysisOptions o;
  o.seed = seed;
  return o;
}

const PathClass& find_class(const SceneAnalysis& a, const std::string& notation) {
  for (const PathClass& c : a.classes)
    if (c.notation == notation) return c;
  throw std::runtime_error("no class " + notation);
}

MethodNeeds pm_needs() {
  MethodNeeds n;
  n.method = "pm";
  n.photon_maps = true;
  n.irradiance_cache = true;
  return n;
}

Material glass() {
  Material m;
  m.kind = MaterialKind::Dielectric;
  m.base_color = Color(1.0f);
  m.ior = 1.5f;
  return m;
}

/// A closed 4 x 2 x 4 m room (x, z in [-2, 2], y in [0, 2]) with a 0.5 m ceiling light above
/// a 0.6 x 0.15 x 0.6 m glass slab on the floor, both in the corner x, z in [1, 2]: the
/// slab's caustic falls on the floor around it. `camera` looks into the room.
SceneData glass_room(const Camera& camera) {
  SceneData s;
  s.source = "glass-room";
  s.materials = {test::lambert(Color(0.6f)), test::lambert(Color(0), Color(40.0f)), glass()};
  using test::add_quad;
  add_quad(s, {-2, 0, -2}, {0, 0, 4}, {4, 0, 0}, 0);                  // floor, normal +y
  add_quad(s, {-2, 2, -2}, {4, 0, 0}, {0, 0, 4}, 0);                  // ceiling, normal -y
  add_quad(s, {-2, 0, -2}, {4, 0, 0}, {0, 2, 0}, 0);                  // back wall z = -2, normal +z
  add_quad(s, {-2, 0, 2}, {0, 2, 0}, {4, 0, 0}, 0);                   // front wall z = 2, normal -z
  add_quad(s, {-2, 0, -2}, {0, 2, 0}, {0, 0, 4}, 0);                  // left wall x = -2, normal +x
  add_quad(s, {2, 0, -2}, {0, 0, 4}, {0, 2, 0}, 0);                   // right wall x = 2, normal -x
  add_quad(s, {1.25f, 1.99f, 1.25f}, {0.5f, 0, 0}, {0, 0, 0.5f}, 1);  // light, normal -y
  // The slab, outward normals: [1.2, 1.8] x [0.01, 0.16] x [1.2, 1.8].
  const Vec3 lo{1.2f, 0.01f, 1.2f};
  const float w = 0.6f, h = 0.15f;
  add_quad(s, lo + Vec3(0, h, 0), {0, 0, w}, {w, 0, 0}, 2);  // top, +y
  add_quad(s, lo, {w, 0, 0}, {0, 0, w}, 2);                  // bottom, -y
  add_quad(s, lo, {0, h, 0}, {w, 0, 0}, 2);                  // z = 1.2, -z
  add_quad(s, lo + Vec3(0, 0, w), {w, 0, 0}, {0, h, 0}, 2);  // z = 1.8, +z
  add_quad(s, lo, {0, 0, w}, {0, h, 0}, 2);                  // x = 1.2, -x
  add_quad(s, lo + Vec3(w, 0, 0), {0, h, 0}, {0, 0, w}, 2);  // x = 1.8, +x
  s.cameras.push_back(camera);
  return s;
}

TEST(Analysis, DefaultSceneKeepsTheCausticMap) {
  SceneData data = load_gltf(test::scene_path("cornell-box"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera camera(cam, 64, 64);
  SceneAnalysis a = analyse_scene(scene, camera, quick_options());
  EXPECT_TRUE(a.specular_surfaces);
  EXPECT_TRUE(find_class(a, "L S+ D E").present);
  EXPECT_TRUE(find_class(a, "L D S+ E").present);
  EXPECT_TRUE(find_class(a, "L (S|D)* D D E").present);
  Decisions d = decide(a, {}, pm_needs());
  EXPECT_TRUE(d.caustic_map.run) << d.caustic_map.line();
  EXPECT_TRUE(d.global_map.run);
  EXPECT_TRUE(d.irradiance_cache.run);
  EXPECT_TRUE(d.specular_recursion.run);
}

/// Every figure of the pilot by name (all but `seconds`, the one timing), for comparisons that
/// print what differs. The static_assert below fails to compile when PilotFigures gains a
/// field: add it here.
std::vector<std::pair<const char*, double>> pilot_figures(const PilotFigures& f) {
  static_assert(sizeof(PilotFigures) == 31 * sizeof(uint64_t),
                "PilotFigures changed: list the new field in pilot_figures()");
  auto d = [](uint64_t v) { return static_cast<double>(v); };
  return {{"eye_rays", d(f.eye_rays)},
          {"eye_background", d(f.eye_background)},
          {"eye_emitter", d(f.eye_emitter)},
          {"eye_emitter_via_specular", d(f.eye_emitter_via_specular)},
          {"eye_specular_first", d(f.eye_specular_first)},
          {"eye_diffuse", d(f.eye_diffuse)},
          {"eye_diffuse_via_specular", d(f.eye_diffuse_via_specular)},
          {"eye_lambertian_lit", d(f.eye_lambertian_lit)},
          {"eye_glossy", d(f.eye_glossy)},
          {"global_emitted", d(f.global_emitted)},
          {"global_stored", d(f.global_stored)},
          {"caustic_emitted", d(f.caustic_emitted)},
          {"caustic_stored", d(f.caustic_stored)},
          {"shadow_emitted", d(f.shadow_emitted)},
          {"shadow_stored", d(f.shadow_stored)},
          {"direct_seen", d(f.direct_seen)},
          {"indirect_seen", d(f.indirect_seen)},
          {"caustic_seen", d(f.caustic_seen)},
          {"direct_seen_via_specular", d(f.direct_seen_via_specular)},
          {"indirect_seen_via_specular", d(f.indirect_seen_via_specular)},
          {"caustic_seen_via_specular", d(f.caustic_seen_via_specular)},
          {"direct_seen_any", d(f.direct_seen_any)},
          {"indirect_seen_any", d(f.indirect_seen_any)},
          {"caustic_seen_any", d(f.caustic_seen_any)},
          {"direct_stored", d(f.direct_stored)},
          {"indirect_stored", d(f.indirect_stored)},
          {"shadow_points", d(f.shadow_points)},
          {"shadow_unanimous", d(f.shadow_unanimous)},
          {"shadow_ray_cost_us", f.shadow_ray_cost_us},
          {"shadow_vote_cost_us", f.shadow_vote_cost_us}};
}

/// Expects two analyses (and pm's decisions from them) to agree in every figure, flag, path
/// class and decision; the report `caustic inspect` prints, timing aside, must be the same
/// text. Returns how many pilot figures differ (for the check that a test can fail).
int expect_same_analysis(const SceneAnalysis& a, const SceneAnalysis& b, const std::string& what,
                         bool expect_equal = true) {
  const auto fa = pilot_figures(a.pilot), fb = pilot_figures(b.pilot);
  int differ = 0;
  for (size_t i = 0; i < fa.size(); ++i) {
    differ += fa[i].second != fb[i].second;
    if (expect_equal) {
      EXPECT_EQ(fa[i].second, fb[i].second) << what << ": pilot." << fa[i].first;
    }
  }
  if (!expect_equal) return differ;
  EXPECT_EQ(a.specular_surfaces, b.specular_surfaces) << what;
  EXPECT_EQ(a.diffuse_surfaces, b.diffuse_surfaces) << what;
  EXPECT_EQ(a.glossy_surfaces, b.glossy_surfaces) << what;
  EXPECT_EQ(a.specular_seen, b.specular_seen) << what;
  EXPECT_EQ(a.caustics_seen, b.caustics_seen) << what;
  EXPECT_EQ(a.indirect_seen, b.indirect_seen) << what;
  EXPECT_EQ(a.lambertian_seen, b.lambertian_seen) << what;
  EXPECT_EQ(a.glossy_seen, b.glossy_seen) << what;
  EXPECT_EQ(a.shadow_map_saving_us, b.shadow_map_saving_us) << what;
  EXPECT_EQ(format_inventory(a.inventory, "s"), format_inventory(b.inventory, "s")) << what;
  EXPECT_GE(a.classes.size(), 7u) << what;
  EXPECT_EQ(a.classes.size(), b.classes.size()) << what;
  for (size_t i = 0; i < std::min(a.classes.size(), b.classes.size()); ++i) {
    EXPECT_EQ(a.classes[i].notation, b.classes[i].notation) << what;
    EXPECT_EQ(a.classes[i].present, b.classes[i].present) << what << ": " << a.classes[i].notation;
    EXPECT_EQ(a.classes[i].evidence, b.classes[i].evidence)
        << what << ": " << a.classes[i].notation;
  }
  for (const MethodNeeds& needs : {pm_needs(), [] {
                                     MethodNeeds n;
                                     n.method = "lightmap";
                                     n.photon_maps = n.lightmaps = true;
                                     return n;
                                   }()}) {
    const Decisions da = decide(a, {}, needs), db = decide(b, {}, needs);
    const auto la = da.all(), lb = db.all();
    for (size_t i = 0; i < la.size(); ++i) {
      EXPECT_EQ(la[i]->run, lb[i]->run) << what << ": " << la[i]->line();
      EXPECT_EQ(la[i]->line(), lb[i]->line()) << what;
    }
  }
  SceneAnalysis ta = a, tb = b;
  ta.pilot.seconds = tb.pilot.seconds = 0;  // the one timing, never part of a decision
  EXPECT_EQ(format_analysis(ta), format_analysis(tb)) << what;
  return differ;
}

// The analysis is a pure function of the scene, the camera and the seed: every pilot figure,
// flag, path class (with its evidence) and decision is the same over two runs and at 1 and 2
// threads. A different seed changes the pilot's figures (so the comparison can fail).
TEST(Analysis, IsDeterministic) {
  SceneData data = load_gltf(test::scene_path("cornell-box"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera camera(cam, 64, 64);
  auto run = [&](int threads, uint64_t seed) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    return analyse_scene(scene, camera, quick_options(seed));
  };
  const SceneAnalysis a = run(2, 7);
  EXPECT_GT(a.pilot.caustic_stored, 0u);
  EXPECT_GT(a.pilot.shadow_points, 0u);
  expect_same_analysis(a, run(2, 7), "two runs at 2 threads");
  expect_same_analysis(a, run(1, 7), "1 thread against 2");
  EXPECT_GT(expect_same_analysis(a, run(2, 8), "another seed", false), 5)
      << "a different seed must change the pilot's figures";
}

// The camera sees neither the glass nor its caustic: the caustic map is skipped. The same
// room with the camera turned toward the slab keeps it (so the rule can fail).
TEST(Analysis, HiddenCausticIsSkippedVisibleOneKept) {
  {
    Scene scene(glass_room(test::camera_at({-1.0f, 1.2f, -1.0f}, {-1.6f, 0.0f, -1.6f}, 0.5f)));
    PerspectiveCamera camera(scene.data().cameras.front(), 48, 48);
    // With the default pilot only ~35 of its photons land in this corner view: too few to rule
    // the caustic out (docs/analysis.md), so the map is kept, and says so.
    SceneAnalysis thin = analyse_scene(scene, camera, quick_options());
    const Decision kept = decide(thin, {}, pm_needs()).caustic_map;
    EXPECT_TRUE(kept.run) << kept.line();
    EXPECT_NE(kept.reason.find("thin evidence"), std::string::npos) << kept.line();
    // A pilot 16 times larger lands enough photons there to decide.
    AnalysisOptions more = quick_options();
    more.global_photons *= 16;
    SceneAnalysis a = analyse_scene(scene, camera, more);
    ASSERT_GE(a.pilot.direct_seen_any + a.pilot.indirect_seen_any, 300u);
    EXPECT_GT(a.pilot.caustic_stored, 1000u) << "the glass must make caustic photons";
    EXPECT_EQ(a.pilot.eye_specular_first, 0u);
    EXPECT_FALSE(find_class(a, "L S+ D E").present) << find_class(a, "L S+ D E").evidence;
    Decisions d = decide(a, {}, pm_needs());
    EXPECT_FALSE(d.caustic_map.run) << d.caustic_map.line();
    EXPECT_FALSE(d.specular_recursion.run) << d.specular_recursion.line();
    EXPECT_TRUE(d.global_map.run);
  }
  {
    Scene scene(glass_room(test::camera_at({-1.0f, 1.2f, -1.0f}, {1.5f, 0.0f, 1.5f}, 0.5f)));
    PerspectiveCamera camera(scene.data().cameras.front(), 48, 48);
    SceneAnalysis a = analyse_scene(scene, camera, quick_options());
    EXPECT_TRUE(find_class(a, "L S+ D E").present) << find_class(a, "L S+ D E").evidence;
    EXPECT_GT(a.pilot.eye_specular_first, 0u);
    EXPECT_TRUE(decide(a, {}, pm_needs()).caustic_map.run);
  }
}

// One lit plane, nothing to bounce light back: no L D D path, so no indirect pass.
TEST(Analysis, LonePlaneHasNoIndirectPass) {
  SceneData s;
  s.source = "plane";
  s.materials = {test::lambert(Color(0.7f))};
  test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);
  PunctualLight l;
  l.kind = PunctualKind::Point;
  l.position = {0, 1, 0};
  l.intensity = Color(5.0f);
  s.lights.push_back(l);
  s.cameras.push_back(test::camera_at({0, 2, 2}, {0, 0, 0}));
  Scene scene(std::move(s));
  PerspectiveCamera camera(scene.data().cameras.front(), 32, 32);
  SceneAnalysis a = analyse_scene(scene, camera, quick_options());
  EXPECT_TRUE(find_class(a, "L D E").present);
  EXPECT_FALSE(find_class(a, "L (S|D)* D D E").present);
  Decisions d = decide(a, {}, pm_needs());
  EXPECT_FALSE(d.global_map.run) << d.global_map.line();
  EXPECT_FALSE(d.irradiance_cache.run) << d.irradiance_cache.line();
  EXPECT_FALSE(d.caustic_map.run);
}

TEST(Analysis, BlackSurfacesAndNoLightsStayQuiet) {
  SceneData s;
  s.source = "black";
  s.materials = {test::lambert(Color(0))};
  test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);
  s.cameras.push_back(test::camera_at({0, 2, 2}, {0, 0, 0}));
  Scene scene(std::move(s));
  PerspectiveCamera camera(scene.data().cameras.front(), 16, 16);
  SceneAnalysis a = analyse_scene(scene, camera, quick_options());
  EXPECT_FALSE(a.diffuse_surfaces);
  Decisions d = decide(a, {}, pm_needs());
  EXPECT_FALSE(d.global_map.run);
  EXPECT_FALSE(d.caustic_map.run);
  EXPECT_FALSE(d.shadow_map.run);
  EXPECT_EQ(a.pilot.global_emitted, 0u);
}

TEST(Analysis, ExplicitModesWinAndOtherMethodsUseNoMaps) {
  SceneData data = load_gltf(test::scene_path("cornell-diffuse"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera camera(cam, 32, 32);
  SceneAnalysis a = analyse_scene(scene, camera, quick_options());
  MapModes modes;
  modes.caustic_map = Mode::On;
  modes.global_map = Mode::Off;
  modes.shadow_map = Mode::On;
  Decisions d = decide(a, modes, pm_needs());
  EXPECT_TRUE(d.caustic_map.run);
  EXPECT_FALSE(d.global_map.run);
  EXPECT_TRUE(d.shadow_map.run);
  EXPECT_FALSE(d.irradiance_cache.run) << "no indirect pass, no cache";
  MethodNeeds path;
  path.method = "path";
  Decisions p = decide(std::nullopt, {}, path);
  for (const Decision* x : p.all()) {
    EXPECT_FALSE(x->run);
    EXPECT_NE(x->reason.find("not used by method path"), std::string::npos) << x->line();
  }
}

/// Renders pm at 24 x 24, 2 spp, seeds 1..5, planned with `modes`; per seed the image mean
/// of each channel, after `check` has seen the decisions and the render.
template <typename Check>
std::array<std::vector<double>, 3> means_over_seeds(const Scene& scene, const MapModes& modes,
                                                    Check check) {
  PerspectiveCamera camera(scene.data().cameras.front(), 24, 24);
  std::array<std::vector<double>, 3> means;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    RenderOptions opt;
    opt.method = Method::Pm;
    opt.spp = 2;
    opt.seed = seed;
    opt.quiet = true;
    opt.pm.global_photons = 20000;
    opt.pm.caustic_photons = 5000;
    Stats plan;
    Decisions d = plan_maps(scene, camera, opt, modes, plan);
    RenderResult r = render(scene, camera, opt);
    check(d, r.stats.to_json());
    for (int c = 0; c < 3; ++c) means[c].push_back(test::image_mean(r.film, c));
  }
  return means;
}

/// Welch's t-test per channel at kAlpha overall (Sidak).
void expect_same_means(const std::array<std::vector<double>, 3>& a,
                       const std::array<std::vector<double>, 3>& b) {
  for (int c = 0; c < 3; ++c)
    EXPECT_GT(test::welch_t_test(a[c], b[c]), test::sidak(kAlpha, 3)) << "channel " << c;
}

// The test: the diffuse-only Cornell box shoots no caustic photons under auto, and
// its image agrees with `--caustic-map on` (Welch's t-test on the image mean over seeds).
TEST(AnalysisRender, DiffuseCornellAutoMatchesCausticMapOn) {
  Scene scene(load_gltf(test::scene_path("cornell-diffuse")));
  auto automatic = means_over_seeds(scene, {}, [](const Decisions& d, const nlohmann::json& j) {
    EXPECT_FALSE(d.caustic_map.run) << d.caustic_map.line();
    EXPECT_FALSE(j.contains("pm.caustic.emitted")) << "auto must shoot no caustic photon";
  });
  MapModes on;
  on.caustic_map = Mode::On;
  auto forced = means_over_seeds(scene, on, [](const Decisions& d, const nlohmann::json& j) {
    EXPECT_TRUE(d.caustic_map.run);
    ASSERT_TRUE(j.contains("pm.caustic.emitted"));
    EXPECT_GT(j["pm.caustic.emitted"]["value"].get<double>(), 0);
    EXPECT_EQ(j["pm.caustic.stored"]["value"].get<double>(), 0);
  });
  expect_same_means(automatic, forced);
}

// Skipping the global map where no L D D path exists loses nothing: the lone plane's image
// under auto agrees with the forced-on one.
TEST(AnalysisRender, SkippedIndirectPassLosesNoLight) {
  SceneData s;
  s.source = "plane";
  s.materials = {test::lambert(Color(0.7f)), test::lambert(Color(0), Color(20.0f))};
  test::add_quad(s, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, 0);
  test::add_quad(s, {-0.2f, 1, -0.2f}, {0.4f, 0, 0}, {0, 0, 0.4f}, 1);  // light facing down
  s.cameras.push_back(test::camera_at({0, 1.5f, 2.5f}, {0, 0, 0}));
  Scene scene(std::move(s));
  auto automatic = means_over_seeds(scene, {}, [](const Decisions& d, const nlohmann::json&) {
    EXPECT_FALSE(d.global_map.run) << d.global_map.line();
  });
  MapModes on;
  on.global_map = Mode::On;
  auto forced = means_over_seeds(
      scene, on, [](const Decisions& d, const nlohmann::json&) { EXPECT_TRUE(d.global_map.run); });
  expect_same_means(automatic, forced);
}

// ---- the commands ----------------------------------------------------------------------

class AnalysisCli : public ::testing::Test {
 protected:
  test::TempDir tmp_{"caustic-analysis"};
};

TEST_F(AnalysisCli, InspectReportsClassesAndDecisions) {
  const auto json = tmp_.path() / "inspect.json";
  auto run = test::run_caustic(
      {"inspect", "scenes/cornell-diffuse/cornell-diffuse.gltf", "--json", json.string()},
      tmp_.path());
  ASSERT_EQ(run.status, 0) << run.err;
  std::string out = test::slurp(tmp_.path() / "stdout");
  EXPECT_NE(out.find("L S+ D E         absent"), std::string::npos) << out;
  EXPECT_NE(out.find("L (S|D)* D D E   present"), std::string::npos) << out;
  EXPECT_NE(out.find("caustic map: skipped, scene has no ideal specular surface"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("no glossy surfaces"), std::string::npos) << out;
  nlohmann::json j = nlohmann::json::parse(test::slurp(json));
  EXPECT_EQ(j["decision.caustic_map.run"]["value"].get<double>(), 0);
  EXPECT_EQ(j["decision.global_map.run"]["value"].get<double>(), 1);
}

TEST_F(AnalysisCli, RenderSaysWhatItSkippedAndWhy) {
  const auto exr = tmp_.path() / "out.exr", stats = tmp_.path() / "stats.json";
  auto run = test::run_caustic(
      {"render", "scenes/cornell-diffuse/cornell-diffuse.gltf", "--width", "16", "--spp", "1",
       "--photons", "5000", "-o", exr.string(), "--stats", stats.string()},
      tmp_.path());
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.err.find("caustic: caustic map: skipped, scene has no ideal specular surface"),
            std::string::npos)
      << run.err;
  nlohmann::json j = nlohmann::json::parse(test::slurp(stats));
  EXPECT_EQ(j["decision.caustic_map"].get<std::string>(),
            "skipped, scene has no ideal specular surface");
  EXPECT_TRUE(j["pass_seconds"].contains("analysis"));
}

TEST_F(AnalysisCli, BadModesAreUsageErrors) {
  const auto exr = tmp_.path() / "out.exr";
  for (std::vector<std::string> bad : {std::vector<std::string>{"--caustic-map", "maybe"},
                                       {"--method", "path", "--shadow-map", "on"},
                                       {"--method", "pm-direct", "--irradiance-cache", "on"}}) {
    std::vector<std::string> args = {"render", "-o", exr.string()};
    args.insert(args.end(), bad.begin(), bad.end());
    auto run = test::run_caustic(args, tmp_.path());
    EXPECT_EQ(run.status, 2) << bad[0] << " " << bad[1];
    EXPECT_EQ(run.err_lines().size(), 1u) << run.err;
    EXPECT_FALSE(test::fs::exists(exr));
  }
  auto run = test::run_caustic({"inspect", "--method", "path"}, tmp_.path());
  EXPECT_EQ(run.status, 2) << run.err;
}

}  // namespace
}  // namespace caustic
