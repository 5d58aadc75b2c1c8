// libFuzzer harness for the command-line parser: the input is split at newlines into a
// subcommand and its arguments, which are parsed (flags into checked options) but never run.
// Every input must parse or fail with one cli::UsageError line; anything else is a finding.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/common.h"

namespace {

using namespace caustic::app;

void parse_command(const std::string& command, const std::vector<std::string>& argv) {
  if (command == "render") {
    (void)parse_render(caustic::cli::Args(command_flags("render", render_flag_names()), argv, 1));
  } else if (command == "study") {
    (void)parse_study(caustic::cli::Args(command_flags("study", study_flag_names()), argv, 1));
  } else {
    std::vector<std::string_view> names = command == "maps"   ? maps_flag_names()
                                          : command == "bake" ? bake_flag_names()
                                                              : inspect_flag_names();
    const caustic::cli::Args args(
        command_flags(command == "maps" || command == "bake" ? command : std::string("inspect"),
                      names),
        argv, 1);
    (void)parse_common(args);
    if (command == "maps" || command == "bake") (void)parse_lightmap_options(args, 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<std::string> words(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == '\n')
      words.emplace_back();
    else
      words.back() += static_cast<char>(data[i]);
  }
  const std::string command = words.front();
  words.erase(words.begin());
  try {
    parse_command(command, words);
  } catch (const caustic::cli::UsageError& e) {
    if (std::string(e.what()).find('\n') != std::string::npos) {
      std::fprintf(stderr, "fuzz_cli: a usage error of more than one line\n");
      std::abort();
    }
  }
  return 0;
}
