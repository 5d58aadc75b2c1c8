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
  const nlohmann::json passes = radiosity_history_json(r);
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

/// What maps is asked for: its flags, read and checked in the order they always were.
struct MapsRequest {
  std::optional<std::string> save;  // --save FILE.cmap
  fs::path out_dir;                 // --out DIR (empty with --save alone)
  CommonOptions common;
  ShootOptions shoot;
  EstimateOptions est;  // its max_radius is the scene's default unless --max-radius
  size_t caustic_k = 0;
  double max_radius = 0;  // --max-radius in m (0: the scene's default)
  ViewOptions view;
  bool use_radiosity = false;  // --solver radiosity
  LightmapOptions lightmap_opts;
  RadiosityOptions radiosity_opts;
  std::string filter;  // --filter as written, for maps.json
};

MapsRequest parse_maps_request(const cli::Args& args) {
  MapsRequest r;
  r.save = args.get("--save");
  if (!args.has("--out") && !r.save) throw UsageError("--out DIR (or --save FILE) is required");
  r.out_dir = args.text("--out", "");
  if (!r.out_dir.empty()) check_output_folder("--out", r.out_dir.string());
  if (r.save) check_writable_destination("--save", *r.save, ".cmap");
  r.common = parse_common(args);
  r.shoot = parse_shoot_options(args, r.common);
  const PhotonMappingOptions pm;
  r.est.k = count_flag(args, "--k", pm.k, 1, 100000);
  r.filter = args.text("--filter", "cone");
  r.est.filter = parse_choice("--filter", r.filter, parse_filter);
  r.caustic_k = count_flag(args, "--caustic-k", pm.caustic_k, 1, 100000);
  r.max_radius = args.real("--max-radius", 0, 1e-9, 1e9);
  r.view.spp = static_cast<int>(count_flag(args, "--spp", 4, 1, 10000000));
  r.view.seed = r.shoot.seed;
  r.use_radiosity = parse_lightmap_solver(args) == LightmapSolver::Radiosity;
  reject_radiosity_flags(args, r.use_radiosity, "--solver radiosity");
  r.lightmap_opts = parse_lightmap_options(args, 0);
  r.radiosity_opts = r.use_radiosity ? parse_radiosity_options(args) : RadiosityOptions();
  if (r.use_radiosity) r.shoot.record_hits = false;  // the lightmaps come from radiosity
  if (r.use_radiosity && r.out_dir.empty())
    throw UsageError("--solver radiosity: its lightmaps go to --out DIR, which is missing");
  return r;
}

/// The lightmaps before the photons are shot: solved by radiosity (with its report), or their
/// texel areas ready for baking; and the seconds their atlas took.
struct LightmapPhase {
  Lightmaps maps;
  std::optional<radiosity::RadiosityReport> report;  // --solver radiosity only
  double atlas_seconds = 0;
};

LightmapPhase lightmap_phase(const Scene& scene, const MapsRequest& r, Stats& stats) {
  Timer atlas_timer;
  if (r.use_radiosity) {
    RadiosityLightmaps solved = radiosity_lightmaps(scene, r.radiosity_opts, stats, r.common.quiet);
    const double atlas_seconds = stats.seconds("lightmaps: atlas and texel areas");
    return {std::move(solved.maps), std::move(solved.report), atlas_seconds};
  }
  Lightmaps maps = prepare_lightmaps(scene.data(), r.lightmap_opts, stats, r.common.quiet);
  return {std::move(maps), std::nullopt, atlas_timer.seconds()};
}

/// Writes the shot photons to `path` (docs/farm.md) and says so on stderr.
void save_map_file(const std::string& path, const Scene& scene, const ShootOptions& shoot,
                   const ShootResult& shot) {
  MapFile file;
  file.scene = scene_digest(scene.data(), false);
  file.shoot = shoot;
  file.global = shot.global;
  file.caustic = shot.caustic;
  file.shadow = shot.shadow;
  const uint64_t sum = write_map_file(path, file);
  std::fprintf(stderr,
               "maps: wrote %s (global %zu, caustic %zu, shadow %zu photons; checksum %s)\n",
               path.c_str(), shot.global.photons.size(), shot.caustic.photons.size(),
               shot.shadow.photons.size(), hex64(sum).c_str());
}

void print_notes(const ShootResult& shot, bool quiet) {
  for (const PhotonSet* s : {&shot.global, &shot.caustic, &shot.shadow})
    if (!s->note.empty() && !quiet) std::fprintf(stderr, "caustic: note: %s\n", s->note.c_str());
}

/// A photon map and the seconds its k-d tree took.
struct TimedMap {
  PhotonMap map;
  double seconds = 0;
};

/// The map of a photon set, which gives it its photons.
TimedMap build_map(std::vector<Photon>&& photons) {
  Timer t;
  PhotonMap map(std::move(photons));
  const double seconds = t.seconds();
  return {std::move(map), seconds};
}

struct BuiltMaps {
  TimedMap global, caustic, shadow;
};

/// The global, caustic and shadow maps, built in that order; `shot` keeps its counts and notes.
BuiltMaps build_maps(ShootResult& shot) {
  TimedMap global = build_map(std::move(shot.global.photons));
  TimedMap caustic = build_map(std::move(shot.caustic.photons));
  TimedMap shadow = build_map(std::move(shot.shadow.photons));
  return {std::move(global), std::move(caustic), std::move(shadow)};
}

/// The pictures of every map seen from the camera, and the maps' PLY point clouds.
void write_views(const Scene& scene, const PerspectiveCamera& camera, const BuiltMaps& maps,
                 const MapsRequest& r, const EstimateOptions& est, const Output& out) {
  const PhotonMappingOptions pm;
  ViewOptions view = r.view;
  view.estimate = est;
  out.image("global", view_radiance(scene, camera, maps.global.map, view), false);
  view.estimate.k = r.caustic_k;
  out.image("caustic", view_radiance(scene, camera, maps.caustic.map, view), false);
  for (int b = 1; b <= 4; ++b) {
    PhotonMap part = caustic_by_bounces(maps.caustic.map, b);
    out.image(b < 4 ? "caustic-" + std::to_string(b) + "-specular" : "caustic-4plus-specular",
              view_radiance(scene, camera, part, view), false);
  }
  out.image("photons-global", view_photon_splats(scene, camera, maps.global.map), true);
  out.image("photons-caustic", view_photon_splats(scene, camera, maps.caustic.map), true);
  out.image("photons-shadow", view_photon_splats(scene, camera, maps.shadow.map), true);
  EstimateOptions shadow_est = est;
  shadow_est.k = pm.shadow_k;  // the shadow photons the renderer's vote consults
  out.image("shadow", view_shadow(scene, camera, maps.shadow.map, shadow_est), false);
  write_ply((out.dir / "global.ply").string(), maps.global.map);
  write_ply((out.dir / "caustic.ply").string(), maps.caustic.map);
  write_ply((out.dir / "shadow.ply").string(), maps.shadow.map);
}

/// maps.json's scene, estimate and maps entries.
nlohmann::json maps_json(const MapsRequest& r, const EstimateOptions& est, const ShootResult& shot,
                         const BuiltMaps& maps) {
  const PhotonMappingOptions pm;
  nlohmann::json j;
  j["scene"] = r.common.scene;
  j["bytes_per_photon_record"] = sizeof(Photon);
  j["estimate"] = {{"k", est.k},
                   {"caustic_k", r.caustic_k},
                   {"shadow_k", pm.shadow_k},
                   {"max_radius_m", est.max_radius},
                   {"filter", r.filter}};
  j["maps"] = {{"global", map_json(shot.global, maps.global.map, maps.global.seconds)},
               {"caustic", map_json(shot.caustic, maps.caustic.map, maps.caustic.seconds)},
               {"shadow", map_json(shot.shadow, maps.shadow.map, maps.shadow.seconds)}};
  return j;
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
  const MapsRequest req = parse_maps_request(args);
  const CommonOptions& common = req.common;

  LoadedScene loaded = load_scene(common);
  const Scene& scene = *loaded.scene;
  if (req.use_radiosity) require_diffuse_surface(scene, common.scene);
  EstimateOptions est = req.est;
  est.max_radius = req.max_radius > 0 ? static_cast<float>(req.max_radius)
                                      : default_search_radius(scene.bounds());
  ThreadLimit threads(common.threads);

  // Lightmaps (docs/lightmaps.md): texel areas before tracing, baked from the global map.
  Stats stats;
  LightmapPhase lm = lightmap_phase(scene, req, stats);
  ShootResult shot = shoot_photons(scene, req.shoot);
  if (req.save) {  // before the maps take the photons (docs/farm.md)
    save_map_file(*req.save, scene, req.shoot, shot);
    if (req.out_dir.empty()) return 0;
  }
  const BakeStats baked =
      req.use_radiosity ? BakeStats() : bake_lightmaps(lm.maps, shot.global, stats);
  print_notes(shot, common.quiet);
  const BuiltMaps maps = build_maps(shot);

  fs::create_directories(req.out_dir);
  Output out{req.out_dir, common.verbose};
  PerspectiveCamera camera(loaded.camera, loaded.size.width, loaded.size.height);
  Timer views;
  write_views(scene, camera, maps, req, est, out);

  nlohmann::json j = maps_json(req, est, shot, maps);
  j["lightmaps"] = lightmaps_json(lm.maps, out, baked, lm.atlas_seconds);
  j["lightmaps"]["solver"] = req.use_radiosity ? "radiosity" : "photons";
  if (lm.report) {
    j["radiosity"] = radiosity_json(*lm.report, req.radiosity_opts);
    write_text_atomic((req.out_dir / "residual.svg").string(), residual_plot(*lm.report));
    if (!common.quiet)
      std::fprintf(stderr, "wrote %s\n", (req.out_dir / "residual.svg").string().c_str());
  }
  j["views_seconds"] = views.seconds();
  j["shooting_stats"] = shot.stats.to_json();
  j["traversal"] = std::string(traversal_name(common.traversal));
  write_text_atomic((req.out_dir / "maps.json").string(), j.dump(2) + "\n");
  char line[512];
  std::snprintf(line, sizeof line,
                "maps: global %zu, caustic %zu, shadow %zu photons stored; pictures in %s",
                maps.global.map.size(), maps.caustic.map.size(), maps.shadow.map.size(),
                req.out_dir.string().c_str());
  report(common, shot.stats, {line});
  return 0;
}

}  // namespace caustic::app
