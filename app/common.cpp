#include "app/common.h"

#include <cmath>
#include <filesystem>

namespace caustic::app {

namespace fs = std::filesystem;
using cli::UsageError;

namespace {

std::string extension_of(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

void check_writable_destination(const std::string& flag, const std::string& path,
                                const std::string& ext) {
  if (extension_of(path) != ext) throw UsageError(flag + ": '" + path + "' must end in " + ext);
  fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw UsageError(flag + ": folder '" + parent.string() + "' does not exist");
}

std::string default_scene() {
  std::string compiled = CAUSTIC_DEFAULT_SCENE;
  if (fs::exists(compiled)) return compiled;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  fs::path rel = exe.parent_path().parent_path() / "scenes/cornell-box/cornell-box.gltf";
  if (!ec && fs::exists(rel)) return rel.string();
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

ImageSize image_size(const cli::Args& args, const Camera& camera) {
  const long long width_flag = args.integer("--width", 0, 1, 16384);
  const long long height_flag = args.integer("--height", 0, 1, 16384);
  const double aspect = camera.aspect > 0 ? camera.aspect : 1.0;
  int width = static_cast<int>(width_flag), height = static_cast<int>(height_flag);
  if (!width && !height) width = 512;
  if (!height) height = std::max(1, static_cast<int>(std::lround(width / aspect)));
  if (!width) width = std::max(1, static_cast<int>(std::lround(height * aspect)));
  return {width, height};
}

cli::FlagSpec traversal_flag() {
  return {"--traversal", "", "robust|fast",
          "Embree ray traversal: robust (watertight at shared edges) or fast (Embree's default "
          "mode, about 20% cheaper "
          "rays, a few rays slip through edges; see docs/architecture.md) (default: robust)"};
}

Traversal parse_traversal_flag(const cli::Args& args) {
  return parse_choice("--traversal", args.text("--traversal", "robust"), parse_traversal);
}

std::vector<cli::FlagSpec> lightmap_flags(int filter) {
  return {
      {"--lightmap-texels-per-meter", "", "T",
       "lightmap texel density per metre of surface, > 0 (default: from --lightmap-texels)"},
      {"--lightmap-texels", "", "N",
       "total texel budget of all lightmap atlases (one per mesh), 16..2^28 (default: 65536)"},
      {"--lightmap-filter", "", "R",
       "lightmap box filter radius in texels within each chart, 0..8 (default: " +
           std::to_string(filter) + ")"},
  };
}

LightmapOptions parse_lightmap_options(const cli::Args& args, int filter) {
  LightmapOptions o;
  o.atlas.texels_per_meter =
      static_cast<float>(args.real("--lightmap-texels-per-meter", 0, 1e-3, 1e6));
  o.atlas.texel_budget =
      static_cast<uint64_t>(args.integer("--lightmap-texels", 65536, 16, 1LL << 28));
  o.filter_radius = static_cast<int>(args.integer("--lightmap-filter", filter, 0, 8));
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("lightmaps: ") + e.what());
  }
  return o;
}

std::vector<cli::FlagSpec> map_mode_flags() {
  return {
      {"--caustic-map", "", "auto|on|off",
       "pm: shoot the caustic map (L S+ D); auto: when the scene analysis finds caustics the "
       "camera sees (default: auto)"},
      {"--global-map", "", "auto|on|off",
       "pm: shoot the global map and run the indirect pass; auto: when indirect light (L D D) "
       "reaches what the camera sees (default: auto)"},
      {"--shadow-map", "", "auto|on|off",
       "pm: skip shadow rays where shadow photons agree (Jensen); auto: when the cost model says "
       "it saves time (default: auto)"},
      {"--irradiance-cache", "", "auto|on|off",
       "pm: cache final-gathered irradiance at Lambertian points; auto: when the indirect pass "
       "runs and the camera sees Lambertian surfaces (default: auto)"},
      {"--lightmaps", "", "auto|on|off",
       "pm methods: bake lightmaps in the shooting pass; auto: when the method reads them "
       "(default: auto)"},
  };
}

MapModes parse_map_modes(const cli::Args& args, Method method) {
  const bool maps =
      method == Method::Pm || method == Method::PmDirect || method == Method::Lightmap;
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
  read("--irradiance-cache", m.irradiance_cache, method == Method::Pm,
       "irradiance cache (pm only)");
  read("--lightmaps", m.lightmaps, maps, "lightmaps");
  if (m.lightmaps == Mode::Off && method == Method::Lightmap)
    throw UsageError("--lightmaps off: method lightmap reads the lightmaps");
  return m;
}

}  // namespace caustic::app
