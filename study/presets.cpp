#include "study/presets.h"

#include <optional>
#include <stdexcept>

#include "study/params.h"

namespace caustic::study {

namespace {

std::string scene_file(const std::string& dir, const std::string& name) {
  return dir + "/" + name + "/" + name + ".gltf";
}

StudySpec sweep(const std::string& name, const std::string& title, const std::string& scene,
                Method method, const std::string& param, const std::vector<std::string>& values,
                RenderOptions base = {}) {
  StudySpec s;
  s.preset = name;
  s.title = title;
  s.scene = scene;
  s.variants = make_variants({method}, base, param, values);
  return s;
}

/// A Mitsuba reference of the study's size, shipped with the tests (tests/data/refs).
ReferenceSpec file_reference(const std::string& scenes_dir, const std::string& name) {
  ReferenceSpec r;
  r.kind = ReferenceSpec::Kind::File;
  r.file = scenes_dir + "/../tests/data/refs/" + name;
  return r;
}

/// The bidirectional methods' presets (docs/bidirectional.md); false for another name.
bool solver_preset(const std::string& name, const std::string& dir, StudySpec& s) {
  s.preset = name;
  s.width = s.height = 64;
  s.budget_kind = BudgetKind::Seconds;
  s.repeats = 4;
  if (name == "bidirectional" || name == "bidirectional-small-light") {
    const bool small = name == "bidirectional-small-light";
    s.title = small ? "Bidirectional methods, equal time: a 1 cm light facing the ceiling"
                    : "Bidirectional methods, equal time: the default Cornell box";
    s.scene = scene_file(dir, small ? "small-light" : "cornell-box");
    s.variants = make_variants({Method::Path, Method::Light, Method::Bdpt, Method::Vcm},
                               RenderOptions{}, "", {});
    s.budgets = {0.5, 1, 2};
    s.reference = file_reference(dir, small ? "small-light-64.exr" : "cornell-box-64.exr");
  } else if (name == "metropolis") {
    s.title = "Metropolis light transport against bdpt at equal time (small light)";
    s.scene = scene_file(dir, "small-light");
    RenderOptions mlt;
    mlt.mlt.bootstrap = 16384;  // as under --time at 64 x 64 (4 per pixel), stated: the study
                                // measures start-up bias, which the bootstrap bounds
    mlt.mlt.chains = 256;
    s.variants = make_variants({Method::Mlt, Method::Bdpt}, mlt, "", {});
    s.budgets = {0.25, 0.5, 1, 2, 4};
    s.reference = file_reference(dir, "small-light-64.exr");
  } else if (name == "distribution-vs-path") {
    s.title = "Distribution ray tracing against path at equal max depth 3 and equal time";
    s.scene = scene_file(dir, "cornell-diffuse");
    RenderOptions depth3;
    depth3.max_depth = 3;
    s.variants = make_variants({Method::Distribution, Method::Path}, depth3, "", {});
    s.budgets = {0.5, 1, 2};
    s.reference.amount = 12;  // path at --max-depth 3 for 12 s
    s.reference.max_depth = 3;
  } else {
    return false;
  }
  return true;
}

/// One-pass pm (--passes 1: one set of maps, eye samples until the budget is spent),
/// progressive pm and sppm (photon passes until the budget is spent), equal time.
StudySpec progressive(const std::string& name, const std::string& title, const std::string& scene) {
  StudySpec s;
  s.preset = name;
  s.title = title;
  s.scene = scene;
  RenderOptions one;
  one.method = Method::Pm;
  apply_param(one, "passes", "1");
  s.variants.push_back({"pm passes=1", "passes", "1", one, {}});
  for (Variant& v : make_variants({Method::Pm, Method::Sppm}, RenderOptions{}, "", {}))
    s.variants.push_back(v);
  s.width = s.height = 32;
  s.budget_kind = BudgetKind::Seconds;
  s.budgets = {1, 2, 4, 8};
  s.repeats = 4;
  return s;
}

}  // namespace

const std::vector<PresetInfo>& presets() {
  static const std::vector<PresetInfo> list = {
      {"termination",
       "path on the a = 0.95 furnace (exact 20): Russian roulette vs fractional termination, equal "
       "time"},
      {"samplers",
       "path on the Cornell box: independent, stratified, Halton, Hammersley, Sobol at equal "
       "samples"},
      {"gather-vs-shoot", "path vs light tracing on the diffuse Cornell box, equal time"},
      {"light-vs-bsdf",
       "path on scenes/veach-mis: light sampling vs BSDF sampling vs MIS, equal samples"},
      {"photon-count", "pm on the diffuse Cornell box as the global map grows: bias falls"},
      {"irradiance-cache",
       "pm on the diffuse Cornell box: irradiance-cache accuracy a vs error and time"},
      {"progressive",
       "one-pass pm vs progressive pm vs sppm on the Cornell box's caustics, equal time: MSE "
       "slopes"},
      {"progressive-furnace",
       "one-pass pm vs progressive pm vs sppm on the a = 0.95 furnace (exact 20), equal time"},
      {"radiosity",
       "radiosity (each solver, the full matrix, texel densities) vs photon lightmaps vs path on "
       "the diffuse Cornell box, equal samples"},
      {"radiosity-caustics",
       "radiosity vs photon lightmaps vs pm vs path on the default scene: what radiosity's "
       "missing caustics cost"},
      {"bidirectional",
       "path, light, bdpt and vcm at equal time on the default scene (Mitsuba's reference)"},
      {"bidirectional-small-light",
       "path, light, bdpt and vcm at equal time on scenes/small-light (a 1 cm light facing the "
       "ceiling)"},
      {"metropolis",
       "mlt against bdpt at equal time on scenes/small-light: start-up bias at "
       "short budgets"},
      {"distribution-vs-path",
       "Cook's distribution ray tracing against path at equal max depth (3) and equal time"},
  };
  return list;
}

namespace {

/// The presets on path tracing's choices (termination, samplers, gathering versus shooting,
/// sampling strategies); nullopt for another name.
std::optional<StudySpec> path_preset(const std::string& name, const std::string& dir) {
  StudySpec s;
  if (name == "termination") {
    s = sweep(name, "Russian roulette versus fractional termination (path, furnace a = 0.95)",
              scene_file(dir, "furnace-0.95"), Method::Path, "termination", {"rr", "fractional"});
    s.width = s.height = 32;
    s.budget_kind = BudgetKind::Seconds;
    s.budgets = {0.25, 0.5, 1, 2};
    s.repeats = 8;
    s.reference.kind = ReferenceSpec::Kind::Analytic;
    s.reference.value = 20;  // 1 / (1 - 0.95)
  } else if (name == "samplers") {
    s = sweep(name, "Samplers at equal samples (path, Cornell box)", scene_file(dir, "cornell-box"),
              Method::Path, "sampler",
              {"independent", "stratified", "halton", "hammersley", "sobol"});
    s.width = s.height = 48;
    s.budget_kind = BudgetKind::Samples;
    s.budgets = {1, 4, 16, 64};
    s.repeats = 6;
    s.reference.amount = 2048;
  } else if (name == "gather-vs-shoot") {
    StudySpec t;
    t.preset = name;
    t.title = "Gathering (path) versus shooting (light tracing), diffuse Cornell box, equal time";
    t.scene = scene_file(dir, "cornell-diffuse");
    t.variants = make_variants({Method::Path, Method::Light}, RenderOptions{}, "", {});
    s = t;
    s.width = s.height = 48;
    s.budget_kind = BudgetKind::Seconds;
    s.budgets = {0.25, 0.5, 1, 2};
    s.repeats = 6;
    s.reference.amount = 40;
  } else if (name == "light-vs-bsdf") {
    s = sweep(name, "Light sampling, BSDF sampling and MIS (path, Veach's plates)",
              scene_file(dir, "veach-mis"), Method::Path, "strategy", {"light", "bsdf", "mis"});
    s.width = 64;
    s.height = 48;
    s.budget_kind = BudgetKind::Samples;
    s.budgets = {1, 4, 16, 64};
    s.repeats = 6;
    s.reference.amount = 2048;
  } else {
    return std::nullopt;
  }
  return s;
}

/// The photon-mapping presets (photon count, irradiance cache, progressive); nullopt for another
/// name.
std::optional<StudySpec> photon_preset(const std::string& name, const std::string& dir) {
  StudySpec s;
  if (name == "photon-count") {
    s = sweep(name,
              "Photon count: pm's bias and variance as the global map grows (diffuse Cornell box, "
              "floor view)",
              scene_file(dir, "cornell-diffuse"), Method::Pm, "photons",
              {"5k", "20k", "80k", "320k"});
    s.camera =
        "floor";  // the light out of view: its edge pixels would swamp the photon maps' error
    s.width = s.height = 32;
    s.budget_kind = BudgetKind::Samples;
    s.budgets = {4};
    s.repeats = 6;
    s.reference.amount = 4096;
  } else if (name == "irradiance-cache") {
    s = sweep(
        name,
        "Irradiance-cache accuracy a: error versus time (pm, diffuse Cornell box, floor view)",
        scene_file(dir, "cornell-diffuse"), Method::Pm, "cache-accuracy",
        {"0.1", "0.2", "0.4", "0.8"});
    s.camera = "floor";
    s.width = s.height = 32;
    s.budget_kind = BudgetKind::Samples;
    s.budgets = {4};
    s.repeats = 6;
    s.reference.amount = 4096;
  } else if (name == "progressive") {
    s = progressive(name,
                    "Accuracy that time buys: one-pass pm, progressive pm and sppm (Cornell box "
                    "with glass and mirror spheres)",
                    scene_file(dir, "cornell-box"));
    s.reference.amount = 160;  // path, seconds: 20 x the largest budget
  } else if (name == "progressive-furnace") {
    s = progressive(name,
                    "Accuracy that time buys: one-pass pm, progressive pm and sppm (furnace "
                    "a = 0.95)",
                    scene_file(dir, "furnace-0.95"));
    s.reference.kind = ReferenceSpec::Kind::Analytic;
    s.reference.value = 20;  // 1 / (1 - 0.95)
  } else {
    return std::nullopt;
  }
  return s;
}

/// The radiosity presets; nullopt for another name.
std::optional<StudySpec> radiosity_preset(const std::string& name, const std::string& dir) {
  StudySpec s;
  if (name == "radiosity" || name == "radiosity-caustics") {
    const bool diffuse = name == "radiosity";
    s.preset = name;
    s.scene = scene_file(dir, diffuse ? "cornell-diffuse" : "cornell-box");
    if (diffuse) {
      s.title =
          "Radiosity: solvers, hierarchical links and the meshing bias against photon lightmaps "
          "and path (diffuse Cornell box)";
      // Each solver at the default texels (hierarchical), the full matrix at 1024 and 4096
      // texels (its n^2 links limit it to few patches), and the meshing bias as the texel
      // density grows.
      for (const std::string solver : {"jacobi", "gauss-seidel", "shooting"})
        for (Variant& v :
             make_variants({Method::Radiosity}, RenderOptions{}, "radiosity-solver", {solver}))
          s.variants.push_back(v);
      for (const std::string texels : {"1024", "4096"}) {
        RenderOptions full;
        full.method = Method::Radiosity;
        apply_param(full, "lightmap-texels", texels);
        apply_param(full, "hierarchical", "off");
        s.variants.push_back({"radiosity hierarchical=off lightmap-texels=" + texels,
                              "hierarchical",
                              "off",
                              full,
                              {}});
      }
      for (Variant& v : make_variants({Method::Radiosity}, RenderOptions{}, "lightmap-texels",
                                      {"256", "1024", "4096"}))
        s.variants.push_back(v);
    } else {
      s.title =
          "Radiosity on the default scene: its caustics are missing (no light through the "
          "mirror and the glass), against photon lightmaps, pm and path";
      s.variants = make_variants({Method::Radiosity, Method::Pm}, RenderOptions{}, "", {});
    }
    for (Variant& v : make_variants({Method::Lightmap, Method::Path}, RenderOptions{}, "", {}))
      s.variants.push_back(v);
    // The light out of view (as photon-count): its edge pixels' variance would swamp the
    // differences between the ways of computing the indirect light.
    if (diffuse) s.camera = "floor";
    s.width = s.height = 48;
    s.budget_kind = BudgetKind::Samples;
    // On the default scene the caustics' share of the image is small: more samples, so that
    // radiosity's bias stands out of the noise.
    s.budgets = diffuse ? std::vector<double>{4, 16} : std::vector<double>{16, 64};
    s.repeats = diffuse ? 2 : 3;
    s.reference.amount = 4096;
  } else {
    return std::nullopt;
  }
  return s;
}

}  // namespace

StudySpec preset(const std::string& name, const std::string& dir) {
  for (auto make : {path_preset, photon_preset, radiosity_preset})
    if (std::optional<StudySpec> s = make(name, dir)) return *s;
  StudySpec s;
  if (!solver_preset(name, dir, s)) {
    std::string names;
    for (const PresetInfo& p : presets()) names += (names.empty() ? "" : ", ") + p.name;
    throw std::invalid_argument("unknown preset '" + name + "' (expected " + names + ")");
  }
  return s;
}

}  // namespace caustic::study
