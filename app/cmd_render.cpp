// caustic render: flags into RenderOptions, then load, render, write.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <cmath>
#include <cstdio>
#include <tuple>

#include "app/common.h"
#include "core/image_io.h"
#include "passes/pass.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::FlagSpec;
using cli::UsageError;

namespace {

std::vector<FlagSpec> render_flags() {
  std::vector<FlagSpec> flags = {
      {"--output", "-o", "OUT.exr",
       "output image, 32-bit float linear RGB OpenEXR (default: render.exr)"},
      {"--method", "", "NAME",
       "raycast | whitted | path | light | pm | pm-direct | lightmap (default: pm)"},
      {"--width", "", "W",
       "image width in pixels, 1..16384 (default: 512, or from --height and the aspect)"},
      {"--height", "", "H",
       "image height in pixels, 1..16384 (default: width / camera aspectRatio, else square)"},
      {"--spp", "", "N",
       "samples per pixel (light: light paths per pixel), 1..10000000 (default: 16)"},
      {"--time", "", "SECONDS",
       "render progressively for this wall-clock budget in seconds; overrides --spp"},
      {"--max-depth", "", "D",
       "maximum scattering events per path, 1..100000 (default: 1024, i.e. Russian roulette ends "
       "paths)"},
      {"--rr-depth", "", "D", "bounces before Russian roulette starts, 1..100000 (default: 3)"},
      {"--termination", "", "rr|fractional",
       "path: Russian roulette (unbiased) or fractional termination, which ends a path once its "
       "throughput falls below --fractional-threshold and is biased (default: rr)"},
      {"--fractional-threshold", "", "F",
       "path: throughput (largest channel, a fraction of 1) below which --termination fractional "
       "ends a path, in (0, 1) (default: 0.01)"},
      {"--strategy", "", "mis|light|bsdf",
       "path: direct light by light and BSDF sampling with MIS, light sampling only, or BSDF "
       "sampling only (misses point lights) (default: mis)"},
      {"--sampler", "", "NAME",
       "independent | stratified | halton | hammersley | sobol (default: sobol)"},
      {"--seed", "", "S", "random seed, a non-negative integer (default: 0)"},
      {"--threads", "", "T", "worker threads, 0 = one per core (default: 0)"},
      traversal_flag(),
      {"--camera", "", "NAME", "camera node name (default: the first camera, depth first)"},
      {"--preview", "", "OUT.png",
       "also write an 8-bit sRGB PNG preview (clamped, not for measuring)"},
      {"--stats", "", "OUT.json", "also write the run's statistics as JSON"},
      {"--aov", "", "LIST",
       "extra EXR layers, comma separated: albedo,normal,depth,variance; pm and pm-direct also "
       "direct,specular,caustic,indirect,cache (default: none)"},
      // Photon mapping (pm, pm-direct); see docs/pm.md.
      {"--photons", "", "N", "pm: photons stored in the global map, 1..2^31 (default: 200000)"},
      {"--caustic-photons", "", "N",
       "pm: photons stored in the caustic map, 0..2^31 (default: 100000)"},
      {"--shadow-photons", "", "N",
       "pm: photons stored in the shadow map, 0..2^31 (default: 100000; used with --shadow-map "
       "on)"},
      {"--k", "", "K", "pm: photons per global-map estimate, 1..100000 (default: 100)"},
      {"--caustic-k", "", "K", "pm: photons per caustic estimate, 1..100000 (default: 50)"},
      {"--max-radius", "", "METRES",
       "pm: photon search radius limit in metres (default: 5% of the scene's bounding-box "
       "diagonal)"},
      {"--filter", "", "NAME",
       "pm: density-estimation filter box | cone | gaussian (default: cone)"},
      {"--gather-rays", "", "N|MxN",
       "pm: final-gather rays per point, N or M x N (theta x phi) strata, 1..65536 (default: 64 = "
       "4x16)"},
      {"--gather-source", "", "photons|lightmap",
       "pm: final-gather ends on Lambertian surfaces read radiance photons or the lightmaps "
       "(default: photons)"},
      {"--cache-accuracy", "", "A",
       "pm: irradiance cache accuracy, Ward's a: a record is used within a x its radius, in (0, "
       "10] (default: 0.25; smaller = more records)"},
      {"--cache-min-pixels", "", "P",
       "pm: smallest record radius, in pixel footprints (world size of a pixel at the record), > 0 "
       "(default: 4)"},
      {"--cache-max-pixels", "", "P",
       "pm: largest record radius, in pixel footprints, >= min (default: 40)"},
      {"--quiet", "-q", "", "no progress bar"},
      {"--help", "-h", "", "print this help"},
  };
  // The maps and passes of photon mapping, each auto|on|off (docs/analysis.md).
  for (FlagSpec f : map_mode_flags()) flags.insert(flags.end() - 2, f);
  for (FlagSpec f : lightmap_flags(default_render_lightmap().filter_radius))
    flags.insert(flags.end() - 2, f);
  return flags;
}

PhotonMappingOptions parse_pm_options(const cli::Args& args) {
  PhotonMappingOptions pm;
  constexpr long long kMaxPhotons = 1LL << 31;
  pm.global_photons = static_cast<uint64_t>(args.integer("--photons", 200000, 1, kMaxPhotons));
  pm.caustic_photons =
      static_cast<uint64_t>(args.integer("--caustic-photons", 100000, 0, kMaxPhotons));
  pm.shadow_photons =
      static_cast<uint64_t>(args.integer("--shadow-photons", 100000, 0, kMaxPhotons));
  pm.k = static_cast<uint32_t>(args.integer("--k", 100, 1, 100000));
  pm.caustic_k = static_cast<uint32_t>(args.integer("--caustic-k", 50, 1, 100000));
  pm.max_radius = static_cast<float>(args.real("--max-radius", 0, 1e-6, 1e9));
  pm.filter = parse_choice("--filter", args.text("--filter", "cone"), parse_filter);
  if (auto g = args.get("--gather-rays"))
    std::tie(pm.gather_theta, pm.gather_phi) = parse_choice("--gather-rays", *g, parse_gather_rays);
  pm.gather_source =
      parse_choice("--gather-source", args.text("--gather-source", "photons"), parse_gather_source);
  pm.lightmap = parse_lightmap_options(args, default_render_lightmap().filter_radius);
  pm.cache.accuracy = static_cast<float>(args.real("--cache-accuracy", 0.25, 1e-3, 10));
  pm.cache.min_pixels = static_cast<float>(args.real("--cache-min-pixels", 4, 1e-3, 1e6));
  pm.cache.max_pixels = static_cast<float>(args.real("--cache-max-pixels", 40, 1e-3, 1e6));
  if (pm.cache.max_pixels < pm.cache.min_pixels)
    throw UsageError("--cache-max-pixels must not be below --cache-min-pixels");
  try {
    pm.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("photon mapping: ") + e.what());
  }
  return pm;
}

FilmLayers parse_layers(const std::string& list) {
  FilmLayers l;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    std::string item =
        list.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (item == "albedo")
      l.albedo = true;
    else if (item == "normal")
      l.normal = true;
    else if (item == "depth")
      l.depth = true;
    else if (item == "variance")
      l.variance = true;
    else if (item == "direct")
      l.direct = true;
    else if (item == "specular")
      l.specular = true;
    else if (item == "caustic")
      l.caustic = true;
    else if (item == "indirect")
      l.indirect = true;
    else if (item == "cache")
      l.cache = true;
    else
      throw UsageError("--aov: unknown layer '" + item +
                       "' (expected albedo, normal, depth, variance, direct, specular, caustic, "
                       "indirect, cache)");
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return l;
}

}  // namespace

int cmd_render(const std::vector<std::string>& argv) {
  const auto specs = render_flags();
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(cli::format_help(
                   "caustic render [SCENE] [options]",
                   "Renders SCENE (default: the shipped Cornell box) into an OpenEXR image.", specs)
                   .c_str(),
               stdout);
    return 0;
  }
  RenderOptions opt;
  opt.method = parse_choice("--method", args.text("--method", "pm"), parse_method);
  opt.sampler = parse_choice("--sampler", args.text("--sampler", "sobol"), parse_sampler_kind);
  opt.spp = static_cast<uint32_t>(args.integer("--spp", 16, 1, 10000000));
  opt.time_budget = args.real("--time", 0, 1e-3, 1e7);
  opt.max_depth = static_cast<int>((args.integer("--max-depth", -1, -1, kMaxPathDepth) == -1
                                        ? kMaxPathDepth
                                        : args.integer("--max-depth", -1, -1, kMaxPathDepth)));
  opt.rr_depth = static_cast<int>(args.integer("--rr-depth", 3, 1, 100000));
  opt.termination =
      parse_choice("--termination", args.text("--termination", "rr"), parse_termination);
  opt.fractional_threshold =
      static_cast<float>(args.real("--fractional-threshold", 0.01, 1e-9, 1 - 1e-6));
  opt.strategy = parse_choice("--strategy", args.text("--strategy", "mis"), parse_strategy);
  if ((args.has("--termination") || args.has("--strategy") || args.has("--fractional-threshold")) &&
      opt.method != Method::Path)
    throw UsageError(
        "--termination, --fractional-threshold and --strategy apply to --method path only");
  if (args.has("--fractional-threshold") && opt.termination != Termination::Fractional)
    throw UsageError("--fractional-threshold needs --termination fractional");
  opt.seed = args.unsigned_integer("--seed", 0);
  opt.quiet = args.flag("--quiet");
  if (auto aov = args.get("--aov")) opt.layers = parse_layers(*aov);
  const bool photon_mapping =
      opt.method == Method::Pm || opt.method == Method::PmDirect || opt.method == Method::Lightmap;
  if (opt.layers.any_component() && !photon_mapping)
    throw UsageError(
        "--aov: direct, specular, caustic, indirect and cache need --method pm, pm-direct or "
        "lightmap");
  opt.pm = parse_pm_options(args);
  if (args.has("--gather-source") && opt.method != Method::Pm)
    throw UsageError("--gather-source applies to --method pm only");
  const MapModes map_modes = parse_map_modes(args, opt.method);
  if (map_modes.lightmaps == Mode::Off && opt.pm.gather_source == GatherSource::Lightmap)
    throw UsageError("--lightmaps off: --gather-source lightmap reads the lightmaps");
  const long long threads = args.integer("--threads", 0, 0, 1024);
  const Traversal traversal = parse_traversal_flag(args);
  args.integer("--width", 0, 1, 16384);  // validated before the (slow) scene load
  args.integer("--height", 0, 1, 16384);
  const std::string output = args.text("--output", "render.exr");
  check_writable_destination("--output", output, ".exr");
  auto preview = args.get("--preview");
  if (preview) check_writable_destination("--preview", *preview, ".png");
  auto stats_path = args.get("--stats");
  if (stats_path) check_writable_destination("--stats", *stats_path, ".json");

  const std::string scene_path =
      args.positionals().empty() ? default_scene() : args.positionals()[0];
  Timer load_timer;
  SceneData data = load_gltf(scene_path);
  const Camera cam = choose_camera(data, args.get("--camera"));
  const auto [width, height] = image_size(args, cam);
  Scene scene(std::move(data), traversal);
  const double load_seconds = load_timer.seconds();
  if (scene.lights().empty())
    std::fprintf(
        stderr,
        "caustic: warning: %s: the scene has no light of non-zero power; the image will be black\n",
        scene_path.c_str());

  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? static_cast<size_t>(threads)
                                          : static_cast<size_t>(tbb::info::default_concurrency()));
  PerspectiveCamera camera(cam, width, height);
  Stats plan_stats;
  plan_maps(scene, camera, opt, map_modes, plan_stats);
  RenderResult result = render(scene, camera, opt);
  result.stats.merge(plan_stats);
  result.stats.add_seconds("load", load_seconds);
  result.stats.add_text("scene", scene_path);
  result.stats.add_text("traversal", std::string(traversal_name(traversal)));
  result.stats.add("triangles", static_cast<double>(scene.triangles().size()), "triangles");
  result.stats.add("lights", static_cast<double>(scene.lights().lights().size()), "lights");

  Timer write_timer;
  Image image = result.film.develop();
  write_exr(output, image);
  if (preview) write_png(*preview, image);
  result.stats.add_seconds("write", write_timer.seconds());
  result.stats.add_text("output", output);
  result.stats.print(stderr);
  if (stats_path) result.stats.write_json(*stats_path);
  return 0;
}

}  // namespace caustic::app
