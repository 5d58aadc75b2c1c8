// The shared flag table: every flag of every subcommand, written once with its one meaning,
// its default (read from the options structs of passes/options.h, so that the help texts and
// the README tables cannot drift from the code) and its range. A subcommand that needs
// another default says so in the table, with the reason. Help texts and the README's tables
// (`caustic flags COMMAND`, checked by a test) are generated from here.
#pragma once

#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/cli.h"
#include "core/sampler.h"
#include "core/scene.h"

namespace caustic::app {

/// `caustic bake`'s photon count: a lightmap is read directly, without final gathering, so it
/// needs more photons than render's global map (PhotonMappingOptions::global_photons).
inline constexpr uint64_t kBakeDefaultPhotons = 1000000;

/// One subcommand's different default for a flag, and why; or one method's, shown after the
/// command's default (command "render --method distribution").
struct DefaultOverride {
  std::string command;       // "maps"
  std::string default_text;  // "4"
  std::string why;           // "the views show the maps, not a converged image"
};

struct FlagDef {
  std::string name;          // "--spp"
  std::string short_name;    // "-o" or empty
  std::string value_name;    // "N"; empty for switches
  std::string meaning;       // what it does, with its range and unit
  std::string default_text;  // empty: no default (required, a switch, or "none")
  std::vector<DefaultOverride> overrides = {};
  /// The default for `command`: an override's, else default_text.
  std::string default_for(std::string_view command) const;
};

/// Every flag.
const std::vector<FlagDef>& flag_table();
/// The flag `name` of the table; throws std::logic_error for a name not in it.
const FlagDef& flag_def(std::string_view name);

/// The parser specs of a subcommand's flags (in the given order), with help texts that end
/// in "(default: ...)" as the table says for `command`. --help is added at the end.
std::vector<cli::FlagSpec> command_flags(std::string_view command,
                                         const std::vector<std::string_view>& names);
/// The same flags as a Markdown table (| flag | meaning | default |), for the README.
std::string markdown_flags(std::string_view command, const std::vector<std::string_view>& names);

/// The flags every subcommand that renders or analyses a scene takes (--width, --height,
/// --camera, --seed, --sampler, --threads, --traversal, --quiet, --verbose), in help order.
const std::vector<std::string_view>& common_flag_names();
/// Concatenation of flag-name lists.
std::vector<std::string_view> join(std::initializer_list<std::vector<std::string_view>> lists);

/// What the common flags say, validated before any scene is loaded.
struct CommonOptions {
  std::string scene;                  // the positional SCENE, or the shipped default
  std::optional<std::string> camera;  // --camera
  int width = 0, height = 0;          // 0: from the other and the camera's aspect ratio
  uint64_t seed = 0;
  SamplerKind sampler = SamplerKind::Sobol;
  int threads = 0;  // 0 = one per core
  Traversal traversal = Traversal::Robust;
  bool quiet = false;    // -q: nothing on stderr on success (warnings about the input still)
  bool verbose = false;  // -v: the full statistics block too
};
CommonOptions parse_common(const cli::Args& args);

/// A count flag ("40k", "1.5M" allowed) in [lo, hi].
uint64_t count_flag(const cli::Args& args, const std::string& flag, uint64_t fallback, uint64_t lo,
                    uint64_t hi);
/// --max-depth: -1 (no limit: kMaxPathDepth) or 1..kMaxPathDepth.
int max_depth_flag(const cli::Args& args);

}  // namespace caustic::app
