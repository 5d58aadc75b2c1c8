// The caustic command: subcommands parse flags into options and call the library.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "app/common.h"
#include "core/version.h"
#include "scenes/loader.h"

namespace caustic {
namespace {

using cli::UsageError;
using namespace app;

const char* kTopHelp =
    "caustic: a physically based photon-mapping renderer for glTF 2.0 scenes\n"
    "\n"
    "usage: caustic <command> [options]\n"
    "\n"
    "commands:\n"
    "  render [SCENE]   render a scene to an image: OpenEXR, or any format by the extension\n"
    "                   of -o (see caustic render --help)\n"
    "  maps [SCENE]     shoot the photon maps and write pictures of them (see caustic maps "
    "--help)\n"
    "  bake [SCENE]     bake lightmaps and write the scene with them attached (see caustic bake "
    "--help)\n"
    "  study [SCENE]    bias, variance and efficiency of methods on a scene (see caustic study "
    "--help)\n"
    "  inspect [SCENE]  the scene's inventory, its light path classes and the maps they need;\n"
    "                   inspect IMAGE.exr: what made an image caustic wrote\n"
    "  compare A B      how two images differ: MSE, relative MSE, means, largest differences\n"
    "  merge PART...    merge the partial EXRs of a split render (see caustic merge --help)\n"
    "  flags COMMAND    COMMAND's flags as a Markdown table (the README's)\n"
    "\n"
    "SCENE is a .gltf or .glb file; without it, the shipped default scene\n"
    "(scenes/cornell-box) is used. caustic --help prints this text, caustic --version\n"
    "the version and the git commit it was built from.\n";

using Command = int (*)(const std::vector<std::string>&);

/// The subcommand named `name`, or nullptr.
Command find_command(const std::string& name) {
  static const std::pair<const char*, Command> kCommands[] = {
      {"render", cmd_render}, {"maps", cmd_maps},       {"bake", cmd_bake},
      {"study", cmd_study},   {"inspect", cmd_inspect}, {"compare", cmd_compare},
      {"merge", cmd_merge},   {"flags", cmd_flags}};
  for (const auto& [n, command] : kCommands)
    if (name == n) return command;
  return nullptr;
}

int run(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::fputs(kTopHelp, args.empty() ? stderr : stdout);
    return args.empty() ? kExitUsage : 0;
  }
  if (args[0] == "--version") {
    std::printf("%s\n", version_string());
    return 0;
  }
  std::string command = args[0];
  args.erase(args.begin());
  if (Command c = find_command(command)) return c(args);
  throw UsageError("unknown command '" + command +
                   "' (expected: render, maps, merge, inspect, bake, study, compare or flags; see "
                   "caustic --help)");
}

}  // namespace
}  // namespace caustic

int main(int argc, char** argv) {
  try {
    return caustic::run(argc, argv);
  } catch (const caustic::cli::UsageError& e) {
    std::fprintf(stderr, "caustic: error: %s\n", e.what());
    return caustic::app::kExitUsage;
  } catch (const caustic::SceneError& e) {
    std::fprintf(stderr, "caustic: error: %s\n", e.what());
    return caustic::app::kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "caustic: error: %s\n", e.what());
    return caustic::app::kExitFailure;
  }
}
