// Pieces shared by the caustic subcommands: destinations, the default scene, cameras.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/cli.h"
#include "core/scene.h"
#include "core/scene_data.h"
#include "passes/pass.h"
#include "passes/plan.h"

namespace caustic::app {

inline constexpr int kExitUsage = 2;  // bad flags or bad input files
inline constexpr int kExitFailure = 1;

/// Usage error unless `path` ends in `ext` and its folder exists.
void check_writable_destination(const std::string& flag, const std::string& path,
                                const std::string& ext);
/// The shipped default scene (scenes/cornell-box).
std::string default_scene();
/// The camera named by --camera, else the first one.
const Camera& choose_camera(const SceneData& data, const std::optional<std::string>& name);
/// Image size from --width/--height and the camera's aspect ratio.
struct ImageSize {
  int width, height;
};
ImageSize image_size(const cli::Args& args, const Camera& camera);

/// Runs a parser of names, turning its std::invalid_argument into a usage error for `flag`.
template <typename Parse>
auto parse_choice(const std::string& flag, const std::string& value, Parse parse) {
  try {
    return parse(value);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(flag + ": " + e.what());
  }
}

/// --traversal robust|fast (Embree's traversal mode, core/scene.h) for every subcommand that
/// builds a scene, and its value.
cli::FlagSpec traversal_flag();
Traversal parse_traversal_flag(const cli::Args& args);

/// The lightmap flags (--lightmap-texels-per-meter, --lightmap-texels, --lightmap-filter),
/// with `filter` as the default filter radius; and their parsing into validated options.
std::vector<cli::FlagSpec> lightmap_flags(int filter);
LightmapOptions parse_lightmap_options(const cli::Args& args, int filter);

/// The `auto|on|off` map flags (--caustic-map, --global-map, --shadow-map,
/// --irradiance-cache, --lightmaps), validated: an explicit on/off for a method that cannot
/// use that map is a usage error.
MapModes parse_map_modes(const cli::Args& args, Method method);
/// The flag specs of parse_map_modes, for help texts.
std::vector<cli::FlagSpec> map_mode_flags();

// Subcommands: each takes the arguments after its name and returns the exit status.
int cmd_render(const std::vector<std::string>& argv);
int cmd_maps(const std::vector<std::string>& argv);
int cmd_bake(const std::vector<std::string>& argv);
int cmd_study(const std::vector<std::string>& argv);
int cmd_inspect(const std::vector<std::string>& argv);

}  // namespace caustic::app
