// caustic maps: shoot the photon maps of a scene and write pictures of each (EXR + PNG), PLY
// point clouds, and maps.json with counts, bytes and seconds.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "app/common.h"
#include "core/image_io.h"
#include "lightmaps/lightmap.h"
#include "photon/dump.h"
#include "photon/shoot.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::FlagSpec;
using cli::UsageError;
namespace fs = std::filesystem;

namespace {

std::vector<FlagSpec> maps_flags() {
  std::vector<FlagSpec> flags = {
      {"--out", "", "DIR", "output folder (created if missing; its parent must exist); required"},
      {"--photons", "", "N", "photons stored in the global map, 0..2^31 (default: 200000)"},
      {"--caustic-photons", "", "N", "photons stored in the caustic map (default: 100000)"},
      {"--shadow-photons", "", "N", "photons stored in the shadow map (default: 100000)"},
      {"--max-emitted", "", "N", "cap on photons emitted per map (default: 64 x the map's target)"},
      {"--termination", "", "NAME",
       "rr (Russian roulette, unbiased) | fractional (biased) (default: rr)"},
      {"--k", "", "K", "photons per density estimate, 1..100000 (default: 50)"},
      {"--max-radius", "", "METRES",
       "largest search radius in metres (default: 5% of the scene's diagonal)"},
      {"--filter", "", "NAME", "box | cone | gaussian density-estimation filter (default: cone)"},
      {"--width", "", "W",
       "picture width in pixels (default: 512, or from --height and the aspect)"},
      {"--height", "", "H",
       "picture height in pixels (default: width / camera aspectRatio, else square)"},
      {"--spp", "", "N", "camera samples per pixel for the radiance views, 1..4096 (default: 4)"},
      {"--camera", "", "NAME", "camera node name (default: the first camera, depth first)"},
      {"--sampler", "", "NAME",
       "photon emission sequence: independent | stratified | halton | hammersley | sobol (default: "
       "sobol)"},
      {"--seed", "", "S", "random seed (default: 0)"},
      {"--threads", "", "T", "worker threads, 0 = one per core (default: 0)"},
      traversal_flag(),
      {"--quiet", "-q", "", "no progress bars"},
      {"--help", "-h", "", "print this help"},
  };
  for (FlagSpec f : lightmap_flags(0))
    flags.insert(flags.end() - 2, f);  // radiance views: unfiltered
  return flags;
}

struct Output {
  fs::path dir;
  bool quiet;
  void image(const std::string& name, const Image& img, bool normalize_preview) const {
    write_exr((dir / (name + ".exr")).string(), img);
    write_png((dir / (name + ".png")).string(),
              normalize_preview ? normalized_for_display(img) : img);
    if (!quiet) std::fprintf(stderr, "wrote %s.exr and .png\n", (dir / name).string().c_str());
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

}  // namespace

int cmd_maps(const std::vector<std::string>& argv) {
  const auto specs = maps_flags();
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(
        cli::format_help(
            "caustic maps [SCENE] --out DIR [options]",
            "Shoots the photon maps of SCENE and writes, into DIR, pictures of each map seen\n"
            "from the camera (EXR + PNG), PLY point clouds, and maps.json.",
            specs)
            .c_str(),
        stdout);
    return 0;
  }
  if (!args.has("--out")) throw UsageError("--out DIR is required");
  const fs::path out_dir = args.text("--out", "");
  if (out_dir.has_parent_path() && !fs::is_directory(out_dir.parent_path()))
    throw UsageError("--out: folder '" + out_dir.parent_path().string() + "' does not exist");
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw UsageError("--out: '" + out_dir.string() + "' exists and is not a folder");

  ShootOptions shoot;
  shoot.global_photons = args.integer("--photons", 200000, 0, 1LL << 31);
  shoot.caustic_photons = args.integer("--caustic-photons", 100000, 0, 1LL << 31);
  shoot.shadow_photons = args.integer("--shadow-photons", 100000, 0, 1LL << 31);
  shoot.max_emitted = args.integer("--max-emitted", 0, 0, 1LL << 42);
  shoot.termination =
      parse_choice("--termination", args.text("--termination", "rr"), parse_termination);
  shoot.sampler = parse_choice("--sampler", args.text("--sampler", "sobol"), parse_sampler_kind);
  shoot.seed = args.unsigned_integer("--seed", 0);
  shoot.quiet = args.flag("--quiet");
  EstimateOptions est;
  est.k = static_cast<size_t>(args.integer("--k", 50, 1, 100000));
  est.filter = parse_choice("--filter", args.text("--filter", "cone"), parse_filter);
  const double max_radius_flag = args.real("--max-radius", 0, 1e-9, 1e9);
  ViewOptions view;
  view.spp = static_cast<int>(args.integer("--spp", 4, 1, 4096));
  view.seed = shoot.seed;
  const LightmapOptions lightmap_opts = parse_lightmap_options(args, 0);
  const long long threads = args.integer("--threads", 0, 0, 1024);
  const Traversal traversal = parse_traversal_flag(args);
  args.integer("--width", 0, 1, 16384);
  args.integer("--height", 0, 1, 16384);

  const std::string scene_path =
      args.positionals().empty() ? default_scene() : args.positionals()[0];
  SceneData data = load_gltf(scene_path);
  const Camera cam = choose_camera(data, args.get("--camera"));
  const auto [width, height] = image_size(args, cam);
  Scene scene(std::move(data), traversal);
  est.max_radius = max_radius_flag > 0 ? static_cast<float>(max_radius_flag)
                                       : std::max(0.05f * length(scene.bounds().extent()), 1e-6f);
  view.estimate = est;
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? static_cast<size_t>(threads)
                                          : static_cast<size_t>(tbb::info::default_concurrency()));

  // Lightmaps (docs/lightmaps.md): texel areas before tracing, baked from the global map.
  Timer atlas_timer;
  Lightmaps lightmaps(scene.data(), lightmap_opts);
  const double atlas_seconds = atlas_timer.seconds();
  shoot.record_hits = shoot.global_photons > 0;
  ShootResult shot = shoot_photons(scene, shoot);
  BakeStats baked = lightmaps.bake(shot.global.photons, shot.global.hits);
  for (const PhotonSet* s : {&shot.global, &shot.caustic, &shot.shadow})
    if (!s->note.empty()) std::fprintf(stderr, "caustic: note: %s\n", s->note.c_str());

  Timer t;
  PhotonMap global(std::move(shot.global.photons));
  const double global_build = t.seconds();
  t = Timer();
  PhotonMap caustic(std::move(shot.caustic.photons));
  const double caustic_build = t.seconds();
  t = Timer();
  PhotonMap shadow(std::move(shot.shadow.photons));
  const double shadow_build = t.seconds();

  fs::create_directories(out_dir);
  Output out{out_dir, shoot.quiet};
  PerspectiveCamera camera(cam, width, height);
  Timer views;
  out.image("global", view_radiance(scene, camera, global, view), false);
  out.image("caustic", view_radiance(scene, camera, caustic, view), false);
  for (int b = 1; b <= 4; ++b) {
    PhotonMap part = caustic_by_bounces(caustic, b);
    out.image(b < 4 ? "caustic-" + std::to_string(b) + "-specular" : "caustic-4plus-specular",
              view_radiance(scene, camera, part, view), false);
  }
  out.image("photons-global", view_photon_splats(scene, camera, global), true);
  out.image("photons-caustic", view_photon_splats(scene, camera, caustic), true);
  out.image("photons-shadow", view_photon_splats(scene, camera, shadow), true);
  out.image("shadow", view_shadow(scene, camera, shadow, est), false);
  nlohmann::json lightmap_files = nlohmann::json::array();
  for (size_t m = 0; m < lightmaps.atlas().meshes.size(); ++m) {
    const MeshAtlas& ma = lightmaps.atlas().meshes[m];
    if (ma.width == 0) continue;
    const std::string stem = lightmap_file_stem(m, ma.name);
    out.image(stem, lightmaps.image(m), true);
    lightmap_files.push_back({{"mesh", m},
                              {"name", ma.name},
                              {"file", stem + ".exr"},
                              {"width", ma.width},
                              {"height", ma.height},
                              {"atlas", ma.from_uv1 ? "TEXCOORD_1" : "automatic charts"},
                              {"charts", ma.charts},
                              {"area_m2", ma.area},
                              {"note", ma.note}});
  }
  write_ply((out_dir / "global.ply").string(), global);
  write_ply((out_dir / "caustic.ply").string(), caustic);
  write_ply((out_dir / "shadow.ply").string(), shadow);

  nlohmann::json j;
  j["scene"] = scene_path;
  j["bytes_per_photon_record"] = sizeof(Photon);
  j["estimate"] = {
      {"k", est.k}, {"max_radius_m", est.max_radius}, {"filter", args.text("--filter", "cone")}};
  j["maps"] = {{"global", map_json(shot.global, global, global_build)},
               {"caustic", map_json(shot.caustic, caustic, caustic_build)},
               {"shadow", map_json(shot.shadow, shadow, shadow_build)}};
  j["lightmaps"] = {
      {"meshes", lightmap_files},
      {"texels", lightmaps.texels()},
      {"texels_per_meter", lightmaps.atlas().texels_per_meter},
      {"bytes_per_texel", lightmaps.bytes_per_texel()},
      {"photons_baked", baked.photons},
      {"atlas_seconds", atlas_seconds},
      {"bake_seconds", baked.seconds},
      {"channels",
       "R G B = front irradiance W/m^2; indirect.*, back.*, back_indirect.*, area (m^2), valid"}};
  j["views_seconds"] = views.seconds();
  j["shooting_stats"] = shot.stats.to_json();
  j["traversal"] = std::string(traversal_name(traversal));
  write_text_atomic((out_dir / "maps.json").string(), j.dump(2) + "\n");
  std::fprintf(stderr, "maps: global %zu, caustic %zu, shadow %zu photons stored; pictures in %s\n",
               global.size(), caustic.size(), shadow.size(), out_dir.string().c_str());
  return 0;
}

}  // namespace caustic::app
