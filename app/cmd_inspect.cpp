// caustic inspect: the scene's inventory, the light path classes it produces and the camera
// sees, and what `auto` decides for each map and pass of photon mapping.
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "app/common.h"
#include "core/image_io.h"
#include "scenes/loader.h"

namespace caustic::app {

std::vector<std::string_view> inspect_flag_names() {
  return join({{"--method", "--eye-rays", "--pilot-photons", "--json", "--width", "--height",
                "--camera", "--seed", "--threads", "--traversal"},
               map_mode_flag_names()});
}

namespace {

/// `caustic inspect OUT.exr`: the image's size, channels and metadata (what made it).
int inspect_image(const cli::Args& args, const std::vector<std::string_view>& flags) {
  const std::string& path = args.positionals()[0];
  for (std::string_view f : flags)
    if (args.has(std::string(f)))
      throw cli::UsageError(std::string(f) + ": inspect of an image (" + path +
                            ") takes no flags; they apply to scenes");
  Image image;
  try {
    image = read_image(path);
  } catch (const std::runtime_error& e) {
    throw cli::UsageError(e.what());
  }
  std::string channels;
  for (const std::string& c : image.channels) channels += (channels.empty() ? "" : " ") + c;
  std::printf("image: %s\n  size: %d x %d px, %zu channels (%s)\n", path.c_str(), image.width,
              image.height, image.channels.size(), channels.c_str());
  for (const auto& [name, value] : image.metadata)
    if (name.rfind("caustic:", 0) == 0) std::printf("  %s: %s\n", name.c_str() + 8, value.c_str());
  return 0;
}

bool is_image_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".exr" || ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".jpg" ||
         ext == ".jpeg" || ext == ".hdr";
}

}  // namespace

int cmd_inspect(const std::vector<std::string>& argv) {
  const auto specs = command_flags("inspect", inspect_flag_names());
  cli::Args args(specs, argv, 1);
  if (!args.flag("--help") && !args.positionals().empty() && is_image_path(args.positionals()[0]))
    return inspect_image(args, inspect_flag_names());
  if (args.flag("--help")) {
    std::fputs(
        cli::format_help(
            "caustic inspect [SCENE] [options]\n       caustic inspect IMAGE.exr",
            "Prints SCENE's inventory, which of Heckbert's light path classes it produces and "
            "the\ncamera sees (from its materials and a short pilot of photons and eye rays), and "
            "what\n`auto` decides for each map and pass of photon mapping. Given an image that "
            "caustic "
            "wrote,\nprints its size, channels and what made it (method, flags, seed, spp, "
            "passes, scene,\nrender seconds, version).",
            specs)
            .c_str(),
        stdout);
    return 0;
  }
  const CommonOptions common = parse_common(args);
  RenderOptions opt;
  opt.method = parse_choice("--method", args.text("--method", "pm"), parse_method);
  if (!uses_photon_maps(opt.method))
    throw cli::UsageError(
        "--method: inspect decides the maps of the photon-mapping methods (pm, pm-direct, "
        "lightmap), got '" +
        std::string(method_name(opt.method)) + "'");
  opt.seed = common.seed;
  const MapModes modes = parse_map_modes(args, opt.method);
  AnalysisOptions ao = analysis_options(opt);
  ao.eye_rays = static_cast<uint32_t>(count_flag(args, "--eye-rays", ao.eye_rays, 1, 1 << 24));
  ao.global_photons =
      static_cast<uint32_t>(count_flag(args, "--pilot-photons", ao.global_photons, 0, 1 << 24));
  ao.caustic_photons = ao.global_photons / 4;
  auto json_path = args.get("--json");
  if (json_path) check_writable_destination("--json", *json_path, ".json");

  LoadedScene loaded = load_scene(common);
  const Scene& scene = *loaded.scene;
  const std::string& scene_path = common.scene;
  const Camera& cam = loaded.camera;
  const auto [width, height] = loaded.size;
  ThreadLimit threads(common.threads);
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
    stats.add_text("traversal", std::string(traversal_name(common.traversal)));
    stats.add("triangles", static_cast<double>(analysis.inventory.triangles), "triangles");
    stats.add("lights.power", average(analysis.inventory.total_power), "W", "total light power");
    add_analysis_stats(stats, analysis);
    add_decision_stats(stats, decisions);
    stats.write_json(*json_path);
  }
  return 0;
}

}  // namespace caustic::app
