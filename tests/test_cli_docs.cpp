// The documentation the user reads says what the binary does: the README's flag tables are
// the shared flag table's (`caustic flags COMMAND`), and every flag a subcommand's --help
// lists is in its README table with the same default.
#include <gtest/gtest.h>

#include <regex>

#include "cli_util.h"

namespace caustic {
namespace {

const char* kCommands[] = {"render", "maps", "bake", "inspect", "study", "compare"};

std::string readme_block(const std::string& readme, const std::string& command) {
  const std::string open = "<!-- flags: " + command + " -->\n", close = "<!-- /flags -->";
  const size_t i = readme.find(open);
  if (i == std::string::npos) return "";
  const size_t j = readme.find(close, i);
  return readme.substr(i + open.size(), j - i - open.size());
}

TEST(CliDocs, ReadmeFlagTablesAreGenerated) {
  test::TempDir tmp("caustic-docs");
  const std::string readme = test::slurp(std::string(CAUSTIC_SOURCE_DIR) + "/README.md");
  for (const char* c : kCommands) {
    auto r = test::run_caustic({"flags", c}, tmp.path());
    ASSERT_EQ(r.status, 0) << c << ": " << r.err;
    const std::string table = test::slurp(tmp.path() / "stdout");
    EXPECT_GT(table.size(), 50u) << c;
    EXPECT_EQ(readme_block(readme, c), table)
        << "README.md's table for " << c << " is not what `caustic flags " << c
        << "` prints; run scripts/update-readme-flags";
  }
}

TEST(CliDocs, HelpListsTheTableFlagsWithTheirDefaults) {
  test::TempDir tmp("caustic-docs");
  for (const char* c : kCommands) {
    ASSERT_EQ(test::run_caustic({c, "--help"}, tmp.path()).status, 0) << c;
    const std::string help = test::slurp(tmp.path() / "stdout");
    ASSERT_EQ(test::run_caustic({"flags", c}, tmp.path()).status, 0) << c;
    const std::string table = test::slurp(tmp.path() / "stdout");
    // Each row: | `-o, --output OUT.exr` | meaning | default |
    const std::regex row(R"(\| `(?:-\w, )?(--[a-z0-9-]+)[^`]*` \| .* \| (.*) \|)");
    int rows = 0;
    for (std::sregex_iterator it(table.begin(), table.end(), row), end; it != end; ++it) {
      ++rows;
      const std::string flag = (*it)[1], def = (*it)[2];
      const bool listed = help.find("  " + flag) != std::string::npos ||
                          help.find(", " + flag) != std::string::npos;
      EXPECT_TRUE(listed) << c << " --help lacks " << flag;
      if (!def.empty()) {
        std::string plain = std::regex_replace(def, std::regex(R"(\\\|)"), "|");
        EXPECT_NE(help.find("(default: " + plain + ")"), std::string::npos)
            << c << " --help: " << flag << " lacks its default " << plain;
      }
    }
    EXPECT_GT(rows, std::string(c) == "compare" ? 1 : 5) << c;
  }
}

// Counts take k, M and G suffixes wherever a count is asked for.
TEST(CliDocs, CountsTakeSuffixes) {
  test::TempDir tmp("caustic-docs");
  const std::string out = (tmp.path() / "x.exr").string();
  auto r = test::run_caustic(
      {"render", "scenes/cornell-diffuse/cornell-diffuse.gltf", "--method", "pm", "--photons", "2k",
       "--caustic-photons", "0.5k", "--spp", "1", "--width", "8", "--height", "8", "-q", "-o", out},
      tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* bad : {"2.5", "1e3", "-1k", "k", "3x"}) {
    auto b = test::run_caustic({"render", "--photons", bad, "-o", out}, tmp.path());
    EXPECT_EQ(b.status, 2) << bad;
    EXPECT_NE(b.err.find("--photons"), std::string::npos) << b.err;
  }
}

}  // namespace
}  // namespace caustic
