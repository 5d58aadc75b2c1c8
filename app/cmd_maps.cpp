// caustic maps: shoot the photon maps of a scene and write pictures of each (EXR + PNG), PLY
// point clouds, the lightmaps (baked from the global map, or solved by radiosity with
// --solver radiosity, then with the residual of every iteration as a plot), and maps.json with
// counts, bytes and seconds.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "app/common.h"
#include "core/digest.h"
#include "core/image_io.h"
#include "lightmaps/lightmap.h"
#include "passes/lightmap.h"
#include "passes/radiosity.h"
#include "photon/dump.h"
#include "photon/map_file.h"
#include "photon/shoot.h"
#include "study/svg.h"

namespace caustic::app {

using cli::UsageError;
namespace fs = std::filesystem;

namespace {

struct Output {
  fs::path dir;
  bool verbose;  // one line per picture written
  void image(const std::string& name, const Image& img, bool normalize_preview) const {
    write_exr((dir / (name + ".exr")).string(), img);
    write_png((dir / (name + ".png")).string(),
              normalize_preview ? normalized_for_display(img) : img);
    if (verbose)
      std::fprintf(stderr, "caustic: wrote %s.exr and .png\n", (dir / name).string().c_str());
  }
};

/// The caustic photons with a given number of ideal specular bounces (4 = four or more).
PhotonMap caustic_by_bounces(const PhotonMap& caustic, int bounces) {
  std::vector<Photon> v;
  for (const Photon& p : caustic.photons())
    if (bounces >= 4 ? p.specular_bounces >= 4 : p.specular_bounces == bounces) v.push_back(p);
  return PhotonMap(std::move(v));
}

nlohmann::json map_json(const PhotonSet& set, const PhotonMap& map, double build_seconds) {
  return {
      {"emitted", set.emitted},
      {"stored", map.size()},
      {"bytes", {{"photons", map.size() * sizeof(Photon)}, {"index", map.index_bytes()}}},
      {"bytes_per_photon",
       map.empty() ? 0.0 : (map.size() * sizeof(Photon) + map.index_bytes()) / double(map.size())},
      {"shooting_seconds", set.seconds},
      {"kdtree_build_seconds", build_seconds},
      {"note", set.note}};
}

/// The shooting options from the flags (photon targets, emission cap, termination, depth).
ShootOptions parse_shoot_options(const cli::Args& args, const CommonOptions& common) {
  const PhotonMappingOptions pm;
  ShootOptions shoot;
  shoot.global_photons = count_flag(args, "--photons", pm.global_photons, 0, kMaxPhotons);
  shoot.caustic_photons = count_flag(args, "--caustic-photons", pm.caustic_photons, 0, kMaxPhotons);
  shoot.shadow_photons = count_flag(args, "--shadow-photons", pm.shadow_photons, 0, kMaxPhotons);
  shoot.max_emitted = count_flag(args, "--max-emitted", 0, 0, kMaxEmitted);
  shoot.termination =
      parse_choice("--termination", args.text("--termination", "rr"), parse_termination);
  shoot.max_depth = max_depth_flag(args);
  shoot.sampler = common.sampler;
  shoot.seed = common.seed;
  shoot.quiet = common.quiet;
  shoot.record_hits = shoot.global_photons > 0;  // for the lightmaps
  return shoot;
}

/// The residual of every radiosity iteration, one line per refinement pass, as an SVG plot.
std::string residual_plot(const radiosity::RadiosityReport& r) {
  std::vector<study::svg::Series> series;
  for (const radiosity::RadiosityReport::Pass& p : r.pass_history) {
    study::svg::Series s;
    s.name = "pass " + std::to_string(p.pass) + " (" + std::to_string(p.links) + " links)";
    for (const radiosity::Iteration& it : p.history) {
      s.x.push_back(it.iteration);
      s.y.push_back(it.residual);
      s.mark.push_back(false);
    }
    series.push_back(s);
  }
  return study::svg::loglog("Radiosity residual per iteration (unshot power / emitted power)",
                            "iteration", "residual", series) +
         "\n";
}

nlohmann::json radiosity_json(const radiosity::RadiosityReport& r, const RadiosityOptions& o) {
  nlohmann::json passes = nlohmann::json::array();
  for (const radiosity::RadiosityReport::Pass& p : r.pass_history) {
    nlohmann::json its = nlohmann::json::array();
    for (const radiosity::Iteration& it : p.history)
      its.push_back({{"iteration", it.iteration},
                     {"residual", it.residual},
                     {"unshot_W", it.unshot},
                     {"seconds", it.seconds}});
    passes.push_back({{"pass", p.pass}, {"links", p.links}, {"iterations", its}});
  }
  return {{"solver", std::string(radiosity::solver_name(o.solver))},
          {"links_kind", o.hierarchical ? "hierarchical" : "full matrix"},
          {"patches", r.leaves},
          {"cells", r.cells},
          {"links", r.links},
          {"residual", r.residual},
          {"emitted_W", r.emitted},
          {"absorbed_W", r.absorbed},
          {"escaped_W", r.escaped},
          {"seconds",
           {{"elements", r.elements_seconds},
            {"links", r.links_seconds},
            {"solve", r.solve_seconds},
            {"gather", r.gather_seconds}}},
          {"history", passes},
          {"plot", "residual.svg"}};
}

nlohmann::json lightmaps_json(const Lightmaps& lightmaps, const Output& out, const BakeStats& baked,
                              double atlas_seconds) {
  nlohmann::json files = nlohmann::json::array();
  for (size_t m = 0; m < lightmaps.atlas().meshes.size(); ++m) {
    const MeshAtlas& ma = lightmaps.atlas().meshes[m];
    if (ma.width == 0) continue;
    const std::string stem = lightmap_file_stem(m, ma.name);
    out.image(stem, lightmaps.image(m), true);
    files.push_back({{"mesh", m},
                     {"name", ma.name},
                     {"file", stem + ".exr"},
                     {"width", ma.width},
                     {"height", ma.height},
                     {"atlas", ma.from_uv1 ? "TEXCOORD_1" : "automatic charts"},
                     {"charts", ma.charts},
                     {"area_m2", ma.area},
                     {"note", ma.note}});
  }
  return {{"meshes", files},
          {"texels", lightmaps.texels()},
          {"texels_per_meter", lightmaps.atlas().texels_per_meter},
          {"bytes_per_texel", lightmaps.bytes_per_texel()},
          {"photons_baked", baked.photons},
          {"atlas_seconds", atlas_seconds},
          {"bake_seconds", baked.seconds},
          {"channels",
           "R G B = front irradiance W/m^2; indirect.*, back.*, back_indirect.*, area (m^2), "
           "valid"}};
}

}  // namespace

std::vector<std::string_view> maps_flag_names() {
  return join(
      {{"--out", "--photons", "--caustic-photons", "--shadow-photons", "--max-emitted",
        "--termination", "--max-depth", "--k", "--caustic-k", "--max-radius", "--filter", "--spp"},
       common_flag_names(),
       lightmap_flag_names(),
       {"--save", "--solver"},
       bake_radiosity_flag_names()});
}

int cmd_maps(const std::vector<std::string>& argv) {
  const auto specs = command_flags("maps", maps_flag_names());
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(
        cli::format_help(
            "caustic maps [SCENE] --out DIR [options]",
            "Shoots the photon maps of SCENE and writes, into DIR, pictures of each map seen\n"
            "from the camera (EXR + PNG), PLY point clouds, the lightmaps, and maps.json.\n"
            "With --solver radiosity the lightmaps are a radiosity solution, and residual.svg\n"
            "plots its residual per iteration.",
            specs)
            .c_str(),
        stdout);
    return 0;
  }
  const auto save = args.get("--save");
  if (!args.has("--out") && !save) throw UsageError("--out DIR (or --save FILE) is required");
  const fs::path out_dir = args.text("--out", "");
  if (!out_dir.empty()) check_output_folder("--out", out_dir.string());
  if (save) check_writable_destination("--save", *save, ".cmap");
  const CommonOptions common = parse_common(args);
  ShootOptions shoot = parse_shoot_options(args, common);
  const PhotonMappingOptions pm;
  EstimateOptions est;
  est.k = count_flag(args, "--k", pm.k, 1, 100000);
  est.filter = parse_choice("--filter", args.text("--filter", "cone"), parse_filter);
  const size_t caustic_k = count_flag(args, "--caustic-k", pm.caustic_k, 1, 100000);
  const double max_radius_flag = args.real("--max-radius", 0, 1e-9, 1e9);
  ViewOptions view;
  view.spp = static_cast<int>(count_flag(args, "--spp", 4, 1, 10000000));
  view.seed = shoot.seed;
  const bool use_radiosity = parse_lightmap_solver(args) == LightmapSolver::Radiosity;
  reject_radiosity_flags(args, use_radiosity, "--solver radiosity");
  const LightmapOptions lightmap_opts = parse_lightmap_options(args, 0);
  const RadiosityOptions radiosity_opts =
      use_radiosity ? parse_radiosity_options(args) : RadiosityOptions();
  if (use_radiosity) shoot.record_hits = false;  // the lightmaps come from radiosity
  if (use_radiosity && out_dir.empty())
    throw UsageError("--solver radiosity: its lightmaps go to --out DIR, which is missing");

  LoadedScene loaded = load_scene(common);
  const Scene& scene = *loaded.scene;
  if (use_radiosity) require_diffuse_surface(scene, common.scene);
  est.max_radius = max_radius_flag > 0 ? static_cast<float>(max_radius_flag)
                                       : default_search_radius(scene.bounds());
  ThreadLimit threads(common.threads);

  // Lightmaps (docs/lightmaps.md): texel areas before tracing, baked from the global map.
  Stats stats;
  Timer atlas_timer;
  std::optional<RadiosityLightmaps> solved;
  if (use_radiosity) solved = radiosity_lightmaps(scene, radiosity_opts, stats, common.quiet);
  Lightmaps lightmaps = use_radiosity
                            ? std::move(solved->maps)
                            : prepare_lightmaps(scene.data(), lightmap_opts, stats, common.quiet);
  const double atlas_seconds =
      use_radiosity ? stats.seconds("lightmaps: atlas and texel areas") : atlas_timer.seconds();
  ShootResult shot = shoot_photons(scene, shoot);
  if (save) {  // before the maps take the photons (docs/farm.md)
    MapFile file;
    file.scene = scene_digest(scene.data(), false);
    file.shoot = shoot;
    file.global = shot.global;
    file.caustic = shot.caustic;
    file.shadow = shot.shadow;
    const uint64_t sum = write_map_file(*save, file);
    std::fprintf(stderr,
                 "maps: wrote %s (global %zu, caustic %zu, shadow %zu photons; checksum %s)\n",
                 save->c_str(), shot.global.photons.size(), shot.caustic.photons.size(),
                 shot.shadow.photons.size(), hex64(sum).c_str());
    if (out_dir.empty()) return 0;
  }
  const BakeStats baked =
      use_radiosity ? BakeStats() : bake_lightmaps(lightmaps, shot.global, stats);
  for (const PhotonSet* s : {&shot.global, &shot.caustic, &shot.shadow})
    if (!s->note.empty() && !common.quiet)
      std::fprintf(stderr, "caustic: note: %s\n", s->note.c_str());

  auto build = [](PhotonSet& set, double& seconds) {
    Timer t;
    PhotonMap map(std::move(set.photons));
    seconds = t.seconds();
    return map;
  };
  double global_build = 0, caustic_build = 0, shadow_build = 0;
  PhotonMap global = build(shot.global, global_build);
  PhotonMap caustic = build(shot.caustic, caustic_build);
  PhotonMap shadow = build(shot.shadow, shadow_build);

  fs::create_directories(out_dir);
  Output out{out_dir, common.verbose};
  PerspectiveCamera camera(loaded.camera, loaded.size.width, loaded.size.height);
  Timer views;
  view.estimate = est;
  out.image("global", view_radiance(scene, camera, global, view), false);
  view.estimate.k = caustic_k;
  out.image("caustic", view_radiance(scene, camera, caustic, view), false);
  for (int b = 1; b <= 4; ++b) {
    PhotonMap part = caustic_by_bounces(caustic, b);
    out.image(b < 4 ? "caustic-" + std::to_string(b) + "-specular" : "caustic-4plus-specular",
              view_radiance(scene, camera, part, view), false);
  }
  out.image("photons-global", view_photon_splats(scene, camera, global), true);
  out.image("photons-caustic", view_photon_splats(scene, camera, caustic), true);
  out.image("photons-shadow", view_photon_splats(scene, camera, shadow), true);
  EstimateOptions shadow_est = est;
  shadow_est.k = pm.shadow_k;  // the shadow photons the renderer's vote consults
  out.image("shadow", view_shadow(scene, camera, shadow, shadow_est), false);
  write_ply((out_dir / "global.ply").string(), global);
  write_ply((out_dir / "caustic.ply").string(), caustic);
  write_ply((out_dir / "shadow.ply").string(), shadow);

  nlohmann::json j;
  j["scene"] = common.scene;
  j["bytes_per_photon_record"] = sizeof(Photon);
  j["estimate"] = {{"k", est.k},
                   {"caustic_k", caustic_k},
                   {"shadow_k", pm.shadow_k},
                   {"max_radius_m", est.max_radius},
                   {"filter", args.text("--filter", "cone")}};
  j["maps"] = {{"global", map_json(shot.global, global, global_build)},
               {"caustic", map_json(shot.caustic, caustic, caustic_build)},
               {"shadow", map_json(shot.shadow, shadow, shadow_build)}};
  j["lightmaps"] = lightmaps_json(lightmaps, out, baked, atlas_seconds);
  j["lightmaps"]["solver"] = use_radiosity ? "radiosity" : "photons";
  if (use_radiosity) {
    j["radiosity"] = radiosity_json(solved->report, radiosity_opts);
    write_text_atomic((out_dir / "residual.svg").string(), residual_plot(solved->report));
    if (!common.quiet)
      std::fprintf(stderr, "wrote %s\n", (out_dir / "residual.svg").string().c_str());
  }
  j["views_seconds"] = views.seconds();
  j["shooting_stats"] = shot.stats.to_json();
  j["traversal"] = std::string(traversal_name(common.traversal));
  write_text_atomic((out_dir / "maps.json").string(), j.dump(2) + "\n");
  char line[512];
  std::snprintf(line, sizeof line,
                "maps: global %zu, caustic %zu, shadow %zu photons stored; pictures in %s",
                global.size(), caustic.size(), shadow.size(), out_dir.string().c_str());
  report(common, shot.stats, {line});
  return 0;
}

}  // namespace caustic::app
