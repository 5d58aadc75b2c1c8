// caustic inspect: the scene's inventory, the light path classes it produces and the camera
// sees, and what `auto` decides for each map and pass of photon mapping.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <cstdio>

#include "app/common.h"
#include "scenes/loader.h"

namespace caustic::app {

using cli::FlagSpec;

namespace {

std::vector<FlagSpec> inspect_flags() {
  return {
      {"--camera", "", "NAME", "camera node name (default: the first camera, depth first)"},
      {"--width", "", "W",
       "image width the decisions are for, in pixels (default: 512, or from --height and the "
       "aspect)"},
      {"--height", "", "H",
       "image height in pixels (default: width / camera aspectRatio, else square)"},
      {"--method", "", "NAME",
       "method whose maps and passes are decided: pm | pm-direct | lightmap (default: pm)"},
      {"--eye-rays", "", "N", "pilot camera rays, 1..16777216 (default: 4096)"},
      {"--pilot-photons", "", "N",
       "pilot photons stored like the global map's, 0..16777216 (default: 8192; the caustic pilot "
       "stores a quarter)"},
      {"--seed", "", "S", "random seed of the pilot, a non-negative integer (default: 0)"},
      {"--threads", "", "T", "worker threads, 0 = one per core (default: 0)"},
      traversal_flag(),
      {"--json", "", "OUT.json", "also write the inventory, classes and decisions as JSON"},
      {"--help", "-h", "", "print this help"},
  };
}

}  // namespace

int cmd_inspect(const std::vector<std::string>& argv) {
  auto specs = inspect_flags();
  for (FlagSpec f : map_mode_flags()) specs.insert(specs.end() - 1, f);
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(
        cli::format_help(
            "caustic inspect [SCENE] [options]",
            "Prints SCENE's inventory, which of Heckbert's light path classes it produces and the\n"
            "camera sees (from its materials and a short pilot of photons and eye rays), and what\n"
            "`auto` decides for each map and pass of photon mapping.",
            specs)
            .c_str(),
        stdout);
    return 0;
  }
  RenderOptions opt;
  opt.method = parse_choice("--method", args.text("--method", "pm"), parse_method);
  if (opt.method != Method::Pm && opt.method != Method::PmDirect && opt.method != Method::Lightmap)
    throw cli::UsageError("--method: inspect decides the maps of pm, pm-direct or lightmap, got '" +
                          std::string(method_name(opt.method)) + "'");
  opt.seed = args.unsigned_integer("--seed", 0);
  const MapModes modes = parse_map_modes(args, opt.method);
  AnalysisOptions ao = analysis_options(opt);
  ao.eye_rays = static_cast<uint32_t>(args.integer("--eye-rays", 4096, 1, 1 << 24));
  ao.global_photons = static_cast<uint32_t>(args.integer("--pilot-photons", 8192, 0, 1 << 24));
  ao.caustic_photons = ao.global_photons / 4;
  const long long threads = args.integer("--threads", 0, 0, 1024);
  const Traversal traversal = parse_traversal_flag(args);
  args.integer("--width", 0, 1, 16384);
  args.integer("--height", 0, 1, 16384);
  auto json_path = args.get("--json");
  if (json_path) check_writable_destination("--json", *json_path, ".json");

  const std::string scene_path =
      args.positionals().empty() ? default_scene() : args.positionals()[0];
  SceneData data = load_gltf(scene_path);
  const Camera cam = choose_camera(data, args.get("--camera"));
  const auto [width, height] = image_size(args, cam);
  Scene scene(std::move(data), traversal);
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? static_cast<size_t>(threads)
                                          : static_cast<size_t>(tbb::info::default_concurrency()));
  PerspectiveCamera camera(cam, width, height);

  const SceneAnalysis analysis = analyse_scene(scene, camera, ao);
  const MethodNeeds needs = method_needs(opt);
  const Decisions decisions = decide(analysis, modes, needs);

  std::string report = format_inventory(analysis.inventory, scene_path);
  report += "  camera: " + cam.name + ", " + std::to_string(width) + " x " +
            std::to_string(height) + " pixels\n";
  report += format_analysis(analysis);
  report += "decisions for --method " + needs.method + ":\n";
  for (const Decision* d : decisions.all()) report += "  " + d->line() + "\n";
  std::fputs(report.c_str(), stdout);

  if (json_path) {
    Stats stats;
    stats.add_text("scene", scene_path);
    stats.add_text("traversal", std::string(traversal_name(traversal)));
    stats.add("triangles", static_cast<double>(analysis.inventory.triangles), "triangles");
    stats.add("lights.power", average(analysis.inventory.total_power), "W", "total light power");
    add_analysis_stats(stats, analysis);
    add_decision_stats(stats, decisions);
    stats.write_json(*json_path);
  }
  return 0;
}

}  // namespace caustic::app
