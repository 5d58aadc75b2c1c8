// Pieces shared by the caustic subcommands: destinations, the default scene, cameras, the
// thread limit, scene loading, and the parsing of flag groups that several subcommands take.
#pragma once

#include <tbb/global_control.h>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/cli.h"
#include "app/flags.h"
#include "core/scene.h"
#include "core/scene_data.h"
#include "passes/analysis.h"
#include "passes/pass.h"
#include "passes/plan.h"
#include "study/study.h"

namespace caustic::app {

inline constexpr int kExitUsage = 2;  // bad flags or bad input files
inline constexpr int kExitFailure = 1;

/// Usage error unless `path` ends in `ext`, its folder exists and can be written, and the
/// path is not a folder or an unwritable file: checked before any work, so that a render
/// never fails only when it is done.
void check_writable_destination(const std::string& flag, const std::string& path,
                                const std::string& ext);
/// check_writable_destination for an image of any format write_image writes (by extension).
void check_image_destination(const std::string& flag, const std::string& path);
/// Usage error unless `dir` can be made a writable output folder (its parent exists; it is
/// a folder or does not exist yet).
void check_output_folder(const std::string& flag, const std::string& dir);
/// The shipped default scene (scenes/cornell-box).
std::string default_scene();
/// The camera named by --camera, else the first one.
const Camera& choose_camera(const SceneData& data, const std::optional<std::string>& name);

/// Image size from --width/--height and the camera's aspect ratio (512 wide by default, or
/// `default_width`).
struct ImageSize {
  int width, height;
};
ImageSize image_size(const CommonOptions& common, const Camera& camera, int default_width = 512);

/// Limits TBB's worker threads to --threads (0 = one per core) while it lives.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);

 private:
  tbb::global_control control_;
};

/// A loaded scene with the chosen camera and image size.
struct LoadedScene {
  std::unique_ptr<Scene> scene;
  Camera camera;
  ImageSize size{0, 0};
  double seconds = 0;  // loading and BVH build
};
LoadedScene load_scene(const CommonOptions& common, int default_width = 512);

/// What a subcommand prints on stderr once it is done: nothing with -q, the summary lines
/// (each prefixed "caustic: ") by default, and the summary then the full statistics block with
/// -v.
void report(const CommonOptions& common, const Stats& stats,
            const std::vector<std::string>& summary);
/// One line of a render's figures: "pm, 512 x 512 px, 16 spp, 13.6 s, 9.8 Mrays/s".
std::string render_summary(const Stats& stats);
/// A rate with an SI prefix and its unit: "9.8 Mrays/s".
std::string si_rate(double value, const std::string& unit);

/// "caustic COMMAND ARGS...", each argument quoted where a shell would need it.
std::string command_line(const std::string& command, const std::vector<std::string>& argv);
/// The metadata every output image carries (caustic:version, caustic:command, caustic:scene,
/// caustic:seed), from the subcommand's name and arguments.
std::vector<std::pair<std::string, std::string>> output_metadata(
    const std::string& command, const std::vector<std::string>& argv, const CommonOptions& common);

/// Runs a parser of names, turning its std::invalid_argument into a usage error for `flag`.
template <typename Parse>
auto parse_choice(const std::string& flag, const std::string& value, Parse parse) {
  try {
    return parse(value);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(flag + ": " + e.what());
  }
}

/// The lightmap flags (--lightmap-texels-per-meter, --lightmap-texels, --lightmap-filter) as
/// validated options, with `filter` as the default filter radius and `budget` as the default
/// texel budget.
LightmapOptions parse_lightmap_options(const cli::Args& args, int filter,
                                       uint64_t budget = LightmapOptions().atlas.texel_budget);
inline const std::vector<std::string_view>& lightmap_flag_names() {
  static const std::vector<std::string_view> n = {"--lightmap-texels-per-meter",
                                                  "--lightmap-texels", "--lightmap-filter"};
  return n;
}

/// The radiosity flags (--radiosity-solver, --radiosity-tolerance, --radiosity-iterations,
/// --radiosity-time, --hierarchical, --radiosity-refine, --radiosity-direct) and the lightmap
/// density flags as validated options. --lightmap-filter is a usage error: radiosity values
/// are not noisy.
RadiosityOptions parse_radiosity_options(const cli::Args& args);
inline const std::vector<std::string_view>& radiosity_flag_names() {
  static const std::vector<std::string_view> n = {
      "--radiosity-solver", "--radiosity-tolerance", "--radiosity-iterations", "--radiosity-time",
      "--hierarchical",     "--radiosity-refine",    "--radiosity-direct"};
  return n;
}
/// Usage error when a radiosity flag is given but `used` is false (`why`: what would use them).
void reject_radiosity_flags(const cli::Args& args, bool used, const std::string& why);
/// The radiosity flags of bake and maps (all but --radiosity-direct, which is render's).
inline const std::vector<std::string_view>& bake_radiosity_flag_names() {
  static const std::vector<std::string_view> n = {"--radiosity-solver",     "--radiosity-tolerance",
                                                  "--radiosity-iterations", "--radiosity-time",
                                                  "--hierarchical",         "--radiosity-refine"};
  return n;
}
/// What fills the lightmaps of bake and maps: --solver photons|radiosity.
enum class LightmapSolver { Photons, Radiosity };
LightmapSolver parse_lightmap_solver(const cli::Args& args);
/// Usage error (naming the scene) unless some surface of the scene is a radiosity patch.
void require_diffuse_surface(const Scene& scene, const std::string& scene_path);

/// The `auto|on|off` map flags (--caustic-map, --global-map, --shadow-map,
/// --irradiance-cache, --lightmaps), validated: an explicit on/off for a method that cannot
/// use that map is a usage error.
MapModes parse_map_modes(const cli::Args& args, Method method);
inline const std::vector<std::string_view>& map_mode_flag_names() {
  static const std::vector<std::string_view> n = {"--caustic-map", "--global-map", "--shadow-map",
                                                  "--irradiance-cache", "--lightmaps"};
  return n;
}

/// The photon-mapping flags of render (photon counts, estimates, gathering, the cache and
/// the lightmaps) as validated options.
PhotonMappingOptions parse_pm_options(const cli::Args& args);
const std::vector<std::string_view>& pm_flag_names();

// Subcommands: each takes the arguments after its name and returns the exit status.
/// What render's flags ask for, checked (destinations too) before any file is read.
struct RenderRequest {
  CommonOptions common;
  RenderOptions options;
  MapModes map_modes;
  std::string output;
  std::optional<std::string> preview, stats;
  bool footprint_textures = true;  // --texture-filter footprint
};
RenderRequest parse_render(const cli::Args& args);

int cmd_render(const std::vector<std::string>& argv);
int cmd_maps(const std::vector<std::string>& argv);
int cmd_bake(const std::vector<std::string>& argv);
/// What study's flags ask for, checked before any render.
struct StudyRequest {
  CommonOptions common;
  study::StudySpec spec;
  std::string out;
};
StudyRequest parse_study(const cli::Args& args);

int cmd_study(const std::vector<std::string>& argv);
int cmd_inspect(const std::vector<std::string>& argv);
int cmd_compare(const std::vector<std::string>& argv);
int cmd_merge(const std::vector<std::string>& argv);
/// `caustic flags COMMAND`: that command's flags as the README's Markdown table.
int cmd_flags(const std::vector<std::string>& argv);
/// The flag names of each subcommand, in help order (without --help).
std::vector<std::string_view> render_flag_names();
std::vector<std::string_view> maps_flag_names();
std::vector<std::string_view> bake_flag_names();
std::vector<std::string_view> inspect_flag_names();
std::vector<std::string_view> merge_flag_names();
std::vector<std::string_view> study_flag_names();
std::vector<std::string_view> compare_flag_names();

}  // namespace caustic::app
