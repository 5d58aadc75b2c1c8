#include "app/common.h"

#include <tbb/info.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <tuple>

#include "core/image_io.h"
#include "core/stats.h"
#include "core/version.h"
#include "scenes/loader.h"

namespace caustic::app {

namespace fs = std::filesystem;
using cli::UsageError;

namespace {

std::string extension_of(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

/// The folder a path's file goes into ("." for a bare name).
fs::path folder_of(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

}  // namespace

void check_writable_destination(const std::string& flag, const std::string& path,
                                const std::string& ext) {
  if (extension_of(path) != ext) throw UsageError(flag + ": '" + path + "' must end in " + ext);
  const fs::path dir = folder_of(path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw UsageError(flag + ": folder '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw UsageError(flag + ": folder '" + dir.string() + "' is not writable");
  if (fs::exists(path, ec)) {
    if (fs::is_directory(path, ec)) throw UsageError(flag + ": '" + path + "' is a folder");
    if (!fs::is_regular_file(path, ec))
      throw UsageError(flag + ": '" + path + "' exists and is not a regular file");
    if (::access(path.c_str(), W_OK) != 0)
      throw UsageError(flag + ": '" + path + "' is not writable");
  }
}

void check_image_destination(const std::string& flag, const std::string& path) {
  const std::string ext = extension_of(path);
  bool known = false;
  try {
    known = can_write_image(path);
  } catch (const std::runtime_error& e) {
    throw UsageError(flag + ": '" + path + "': " + e.what());
  }
  if (!known)
    throw UsageError(flag + ": '" + path + "': no image format is known by the extension '" + ext +
                     "' (.exr, .png, .jpg, .tif, .hdr, or any other OpenImageIO writes)");
  check_writable_destination(flag, path, ext);
}

void check_output_folder(const std::string& flag, const std::string& dir) {
  std::error_code ec;
  const fs::path parent = folder_of(fs::path(dir).lexically_normal().string());
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw UsageError(flag + ": '" + dir + "' exists and is not a folder");
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
      throw UsageError(flag + ": folder '" + dir + "' is not writable");
    return;
  }
  if (!fs::is_directory(parent, ec))
    throw UsageError(flag + ": folder '" + parent.string() + "' does not exist");
  if (::access(parent.c_str(), W_OK | X_OK) != 0)
    throw UsageError(flag + ": folder '" + parent.string() + "' is not writable");
}

std::string default_scene() {
  // An installed command (P/bin/caustic) reads P/share/caustic/scenes; a build tree's reads the
  // source tree it was configured from.
  const fs::path scene = "scenes/cornell-box/cornell-box.gltf";
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share/caustic" / scene;
    if (fs::exists(installed, ec)) return installed.string();
  }
  const std::string compiled = CAUSTIC_DEFAULT_SCENE;
  if (fs::exists(compiled, ec)) return compiled;
  if (!ec) {
    const fs::path beside = exe.parent_path().parent_path() / scene;
    if (fs::exists(beside, ec)) return beside.string();
  }
  return compiled;
}

const Camera& choose_camera(const SceneData& data, const std::optional<std::string>& name) {
  if (!name) return data.cameras.front();
  for (const Camera& c : data.cameras)
    if (c.name == *name) return c;
  std::string names;
  for (const Camera& c : data.cameras) names += (names.empty() ? "" : ", ") + c.name;
  throw UsageError("--camera: no camera named '" + *name + "' in " + data.source +
                   " (cameras: " + names + ")");
}

ImageSize image_size(const CommonOptions& common, const Camera& camera, int default_width) {
  const double aspect = camera.aspect > 0 ? camera.aspect : 1.0;
  int width = common.width, height = common.height;
  if (!width && !height) width = default_width;
  if (!height) height = std::max(1, static_cast<int>(std::lround(width / aspect)));
  if (!width) width = std::max(1, static_cast<int>(std::lround(height * aspect)));
  return {std::min(width, kMaxImageSide), std::min(height, kMaxImageSide)};
}

ThreadLimit::ThreadLimit(int threads)
    : control_(tbb::global_control::max_allowed_parallelism,
               threads > 0 ? static_cast<size_t>(threads)
                           : static_cast<size_t>(tbb::info::default_concurrency())) {}

LoadedScene load_scene(const CommonOptions& common, int default_width) {
  Timer timer;
  SceneData data = load_gltf(common.scene);
  LoadedScene out;
  out.camera = choose_camera(data, common.camera);
  out.size = image_size(common, out.camera, default_width);
  out.scene = std::make_unique<Scene>(std::move(data), common.traversal);
  out.seconds = timer.seconds();
  return out;
}

void report(const CommonOptions& common, const Stats& stats,
            const std::vector<std::string>& summary) {
  if (common.quiet) return;
  for (const std::string& line : summary) std::fprintf(stderr, "caustic: %s\n", line.c_str());
  if (common.verbose) stats.print(stderr);
}

std::string command_line(const std::string& command, const std::vector<std::string>& argv) {
  std::string line = "caustic " + command;
  for (const std::string& a : argv) {
    const bool plain = !a.empty() && a.find_first_of(" \t'\"\\$") == std::string::npos;
    line += " " + (plain ? a : "'" + a + "'");
  }
  return line;
}

std::vector<std::pair<std::string, std::string>> output_metadata(
    const std::string& command, const std::vector<std::string>& argv, const CommonOptions& common) {
  std::error_code ec;
  const fs::path scene = fs::absolute(common.scene, ec);
  return {{"caustic:version", version_string()},
          {"caustic:command", command_line(command, argv)},
          {"caustic:scene", ec ? common.scene : scene.lexically_normal().string()},
          {"caustic:seed", std::to_string(common.seed)}};
}

std::string si_rate(double value, const std::string& unit) {
  static const char* kPrefixes[] = {"", "k", "M", "G", "T"};
  int p = 0;
  while (p < 4 && std::fabs(value) >= 1000) value /= 1000, ++p;
  char b[64];
  std::snprintf(b, sizeof b, unit.empty() ? "%.3g%s%s" : "%.3g %s%s", value, kPrefixes[p],
                unit.c_str());
  return b;
}

std::string render_summary(const Stats& stats) {
  char b[320];
  const double spp = stats.value("samples_per_pixel").value_or(0);
  // Progressive photon mapping: its photon passes (one-pass pm says nothing more).
  const double passes = stats.value("sppm.passes").value_or(stats.value("pm.passes").value_or(1));
  char pass_text[48] = "";
  if (passes > 1) std::snprintf(pass_text, sizeof pass_text, " in %g photon passes", passes);
  std::snprintf(b, sizeof b, "%s, %g x %g px, %g %s%s, %.3g s (render %.3g s), %s",
                stats.text("method").value_or("?").c_str(), stats.value("width").value_or(0),
                stats.value("height").value_or(0), spp,
                stats.text("method") == "light" ? "light paths/px" : "spp", pass_text,
                stats.total_seconds(), stats.seconds("render"),
                si_rate(stats.value("rays_per_second").value_or(0), "rays/s").c_str());
  return b;
}

LightmapOptions parse_lightmap_options(const cli::Args& args, int filter, uint64_t budget) {
  LightmapOptions o;
  o.atlas.texels_per_meter =
      static_cast<float>(args.real("--lightmap-texels-per-meter", 0, 1e-3, 1e6));
  o.atlas.texel_budget = count_flag(args, "--lightmap-texels", budget, 16, 1ull << 28);
  o.filter_radius = static_cast<int>(args.integer("--lightmap-filter", filter, 0, 8));
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("lightmaps: ") + e.what());
  }
  return o;
}

RadiosityOptions parse_radiosity_options(const cli::Args& args) {
  RadiosityOptions o;
  o.solver =
      parse_choice("--radiosity-solver",
                   args.text("--radiosity-solver", std::string(radiosity::solver_name(o.solver))),
                   radiosity::parse_solver);
  if (auto t = args.get("--radiosity-tolerance")) {
    char* end = nullptr;
    const double v = std::strtod(t->c_str(), &end);
    if (t->empty() || *end != 0 || !(v > 0) || !(v < 1))
      throw UsageError("--radiosity-tolerance: expected a number in (0, 1), got '" + *t + "'");
    o.tolerance = v;
  }
  o.max_iterations = static_cast<uint32_t>(
      count_flag(args, "--radiosity-iterations", o.max_iterations, 1, 1000000));
  o.time_budget = args.real("--radiosity-time", 0, 1e-3, 1e7);
  if (auto h = args.get("--hierarchical")) {
    if (*h != "on" && *h != "off")
      throw UsageError("--hierarchical: expected on or off, got '" + *h + "'");
    o.hierarchical = *h == "on";
  }
  if (auto r = args.get("--radiosity-refine")) {
    char* end = nullptr;
    const double v = std::strtod(r->c_str(), &end);
    if (r->empty() || *end != 0 || !(v > 0) || !(v < 1))
      throw UsageError("--radiosity-refine: expected a number in (0, 1), got '" + *r + "'");
    o.refine = v;
  }
  if (auto d = args.get("--radiosity-direct")) {
    if (*d != "trace" && *d != "lightmap")
      throw UsageError("--radiosity-direct: expected trace or lightmap, got '" + *d + "'");
    o.direct_from_lightmap = *d == "lightmap";
  }
  if (args.has("--lightmap-filter"))
    throw UsageError("--lightmap-filter: radiosity lightmaps are not noisy and are never filtered");
  o.lightmap = parse_lightmap_options(args, 0, o.lightmap.atlas.texel_budget);
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return o;
}

void reject_radiosity_flags(const cli::Args& args, bool used, const std::string& why) {
  if (used) return;
  for (std::string_view f : radiosity_flag_names())
    if (args.has(std::string(f))) throw UsageError(std::string(f) + " applies to " + why + " only");
}

LightmapSolver parse_lightmap_solver(const cli::Args& args) {
  const std::string v = args.text("--solver", "photons");
  if (v == "photons") return LightmapSolver::Photons;
  if (v == "radiosity") return LightmapSolver::Radiosity;
  throw UsageError("--solver: expected photons or radiosity, got '" + v + "'");
}

void require_diffuse_surface(const Scene& scene, const std::string& scene_path) {
  if (!radiosity::has_diffuse_surface(scene.data()))
    throw UsageError(scene_path +
                     ": the scene has no diffuse surface (every surface is an ideal mirror or "
                     "glass), so radiosity has no patches");
}

MapModes parse_map_modes(const cli::Args& args, Method method) {
  const bool maps = uses_photon_maps(method);
  MapModes m;
  auto read = [&](const char* flag, Mode& mode, bool usable, const char* who) {
    auto v = args.get(flag);
    if (!v) return;
    mode = parse_choice(flag, *v, parse_mode);
    if (mode != Mode::Auto && !usable)
      throw UsageError(std::string(flag) + " " + *v + ": method " +
                       std::string(method_name(method)) + " uses no " + who);
  };
  read("--caustic-map", m.caustic_map, maps, "caustic map");
  read("--global-map", m.global_map, maps, "global map");
  read("--shadow-map", m.shadow_map, maps, "shadow map");
  read("--irradiance-cache", m.irradiance_cache, method_info(method).irradiance_cache,
       "irradiance cache (pm only)");
  read("--lightmaps", m.lightmaps, maps, "lightmaps");
  if (m.lightmaps == Mode::Off && method == Method::Lightmap)
    throw UsageError("--lightmaps off: method lightmap reads the lightmaps");
  return m;
}

const std::vector<std::string_view>& pm_flag_names() {
  static const std::vector<std::string_view> n = {
      "--photons",       "--caustic-photons", "--shadow-photons",   "--k",
      "--caustic-k",     "--max-radius",      "--filter",           "--gather-rays",
      "--gather-source", "--cache-accuracy",  "--cache-min-pixels", "--cache-max-pixels"};
  return n;
}

PhotonMappingOptions parse_pm_options(const cli::Args& args) {
  PhotonMappingOptions pm;
  pm.global_photons = count_flag(args, "--photons", pm.global_photons, 0, kMaxPhotons);
  pm.caustic_photons = count_flag(args, "--caustic-photons", pm.caustic_photons, 0, kMaxPhotons);
  pm.shadow_photons = count_flag(args, "--shadow-photons", pm.shadow_photons, 0, kMaxPhotons);
  pm.k = static_cast<uint32_t>(count_flag(args, "--k", pm.k, 1, 100000));
  pm.caustic_k = static_cast<uint32_t>(count_flag(args, "--caustic-k", pm.caustic_k, 1, 100000));
  pm.max_radius = static_cast<float>(args.real("--max-radius", 0, 1e-9, 1e9));
  pm.filter = parse_choice("--filter", args.text("--filter", "cone"), parse_filter);
  if (auto g = args.get("--gather-rays"))
    std::tie(pm.gather_theta, pm.gather_phi) = parse_choice("--gather-rays", *g, parse_gather_rays);
  pm.gather_source =
      parse_choice("--gather-source", args.text("--gather-source", "photons"), parse_gather_source);
  pm.lightmap = parse_lightmap_options(args, default_render_lightmap().filter_radius);
  pm.cache.accuracy =
      static_cast<float>(args.real("--cache-accuracy", pm.cache.accuracy, 1e-3, 10));
  pm.cache.min_pixels =
      static_cast<float>(args.real("--cache-min-pixels", pm.cache.min_pixels, 1e-3, 1e6));
  pm.cache.max_pixels =
      static_cast<float>(args.real("--cache-max-pixels", pm.cache.max_pixels, 1e-3, 1e6));
  if (pm.cache.max_pixels < pm.cache.min_pixels)
    throw UsageError("--cache-max-pixels must not be below --cache-min-pixels");
  // A map with no photons is not shot (plan_maps turns it off).
  pm.global_map = pm.global_photons > 0;
  pm.caustic_map = pm.caustic_photons > 0;
  try {
    pm.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("photon mapping: ") + e.what());
  }
  return pm;
}

int cmd_flags(const std::vector<std::string>& argv) {
  if (argv.size() != 1)
    throw UsageError(
        "flags: expected one command (render, maps, merge, bake, inspect, study or compare)");
  const std::string& c = argv[0];
  std::vector<std::string_view> names;
  if (c == "render")
    names = render_flag_names();
  else if (c == "maps")
    names = maps_flag_names();
  else if (c == "bake")
    names = bake_flag_names();
  else if (c == "inspect")
    names = inspect_flag_names();
  else if (c == "study")
    names = study_flag_names();
  else if (c == "compare")
    names = compare_flag_names();
  else if (c == "merge")
    names = merge_flag_names();
  else
    throw UsageError("flags: unknown command '" + c + "'");
  std::fputs(markdown_flags(c, names).c_str(), stdout);
  return 0;
}

}  // namespace caustic::app
