// caustic render: flags into RenderOptions, then load, render, write.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <cstdio>

#include "app/common.h"
#include "core/image_io.h"
#include "passes/pass.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::FlagSpec;
using cli::UsageError;

namespace {

std::vector<FlagSpec> render_flags() {
  return {
      {"--output", "-o", "OUT.exr", "output image, 32-bit float linear RGB OpenEXR (default: render.exr)"},
      {"--method", "", "NAME", "raycast | whitted | path | light (default: path)"},
      {"--width", "", "W", "image width in pixels, 1..16384 (default: 512, or from --height and the aspect)"},
      {"--height", "", "H", "image height in pixels, 1..16384 (default: width / camera aspectRatio, else square)"},
      {"--spp", "", "N", "samples per pixel (light: light paths per pixel), 1..10000000 (default: 16)"},
      {"--time", "", "SECONDS", "render progressively for this wall-clock budget in seconds; overrides --spp"},
      {"--max-depth", "", "D", "maximum scattering events per path, 1..100000 (default: 1024, i.e. Russian roulette ends paths)"},
      {"--rr-depth", "", "D", "bounces before Russian roulette starts, 1..100000 (default: 3)"},
      {"--sampler", "", "NAME", "independent | stratified | halton | hammersley | sobol (default: sobol)"},
      {"--seed", "", "S", "random seed, a non-negative integer (default: 0)"},
      {"--threads", "", "T", "worker threads, 0 = one per core (default: 0)"},
      {"--camera", "", "NAME", "camera node name (default: the first camera, depth first)"},
      {"--preview", "", "OUT.png", "also write an 8-bit sRGB PNG preview (clamped, not for measuring)"},
      {"--stats", "", "OUT.json", "also write the run's statistics as JSON"},
      {"--aov", "", "LIST", "extra EXR layers, comma separated: albedo,normal,depth,variance (default: none)"},
      {"--quiet", "-q", "", "no progress bar"},
      {"--help", "-h", "", "print this help"},
  };
}

FilmLayers parse_layers(const std::string& list) {
  FilmLayers l;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    std::string item = list.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (item == "albedo") l.albedo = true;
    else if (item == "normal") l.normal = true;
    else if (item == "depth") l.depth = true;
    else if (item == "variance") l.variance = true;
    else throw UsageError("--aov: unknown layer '" + item + "' (expected albedo, normal, depth, variance)");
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
    std::fputs(cli::format_help("caustic render [SCENE] [options]",
                                "Renders SCENE (default: the shipped Cornell box) into an OpenEXR image.", specs)
                   .c_str(),
               stdout);
    return 0;
  }
  RenderOptions opt;
  opt.method = parse_choice("--method", args.text("--method", "path"), parse_method);
  opt.sampler = parse_choice("--sampler", args.text("--sampler", "sobol"), parse_sampler_kind);
  opt.spp = static_cast<uint32_t>(args.integer("--spp", 16, 1, 10000000));
  opt.time_budget = args.real("--time", 0, 1e-3, 1e7);
  opt.max_depth = static_cast<int>(args.integer("--max-depth", 1024, 1, 100000));
  opt.rr_depth = static_cast<int>(args.integer("--rr-depth", 3, 1, 100000));
  opt.seed = args.unsigned_integer("--seed", 0);
  opt.quiet = args.flag("--quiet");
  if (auto aov = args.get("--aov")) opt.layers = parse_layers(*aov);
  const long long threads = args.integer("--threads", 0, 0, 1024);
  args.integer("--width", 0, 1, 16384);  // validated before the (slow) scene load
  args.integer("--height", 0, 1, 16384);
  const std::string output = args.text("--output", "render.exr");
  check_writable_destination("--output", output, ".exr");
  auto preview = args.get("--preview");
  if (preview) check_writable_destination("--preview", *preview, ".png");
  auto stats_path = args.get("--stats");
  if (stats_path) check_writable_destination("--stats", *stats_path, ".json");

  const std::string scene_path = args.positionals().empty() ? default_scene() : args.positionals()[0];
  Timer load_timer;
  SceneData data = load_gltf(scene_path);
  const Camera cam = choose_camera(data, args.get("--camera"));
  const auto [width, height] = image_size(args, cam);
  Scene scene(std::move(data));
  const double load_seconds = load_timer.seconds();
  if (scene.lights().empty())
    std::fprintf(stderr, "caustic: warning: %s: the scene has no light of non-zero power; the image will be black\n",
                 scene_path.c_str());

  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? static_cast<size_t>(threads) : static_cast<size_t>(tbb::info::default_concurrency()));
  PerspectiveCamera camera(cam, width, height);
  RenderResult result = render(scene, camera, opt);
  result.stats.add_seconds("load", load_seconds);
  result.stats.add_text("scene", scene_path);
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
