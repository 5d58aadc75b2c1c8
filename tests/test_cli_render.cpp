// The caustic command's successful paths: every method writes an EXR that reads back with
// the requested layers, the PNG preview and the stats JSON are written, `--time` renders
// progressively within its budget, help documents every flag, and `--threads` / `--seed`
// give bit-identical images.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::run_caustic;

class CliRender : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  test::CommandResult run(std::vector<std::string> args) { return run_caustic(args, dir_); }
  test::TempDir tmp_{"caustic-render"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(CliRender, EveryMethodWritesAnExrWithLayers) {
  for (const char* method : {"raycast", "whitted", "path", "light", "pm", "pm-direct"}) {
    auto r = run({"render", "-o", path("out.exr"), "--method", method, "--width", "20", "--height",
                  "12", "--spp", "2", "--aov", "albedo,normal,depth,variance", "--preview",
                  path("out.png"), "--stats", path("stats.json"), "-q"});
    ASSERT_EQ(r.status, 0) << method << ": " << r.err;
    Image img = read_image(path("out.exr"));
    EXPECT_EQ(img.width, 20);
    EXPECT_EQ(img.height, 12);
    std::vector<std::string> want = {
        "R",        "G",        "B",       "albedo.R",   "albedo.G",   "albedo.B",  "normal.X",
        "normal.Y", "normal.Z", "depth.Z", "variance.R", "variance.G", "variance.B"};
    for (const std::string& c : want)
      EXPECT_NE(std::find(img.channels.begin(), img.channels.end(), c), img.channels.end())
          << method << " " << c;
    Image png = read_image(path("out.png"));
    EXPECT_EQ(png.width, 20);
    auto stats = nlohmann::json::parse(test::slurp(path("stats.json")));
    EXPECT_EQ(stats["method"], method);
    EXPECT_EQ(stats["samples_per_pixel"]["value"].get<double>(), 2);
    EXPECT_GT(stats["rays"]["value"].get<double>(), 0);
    EXPECT_GT(stats["pass_seconds"]["render"].get<double>(), 0);
    EXPECT_EQ(r.err, "") << "-q prints nothing (the stats are in the JSON)";
    // No temporary files are left beside the outputs.
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  }
}

TEST_F(CliRender, TimeBudgetRendersProgressively) {
  // path: the progressive driver is shared by every method, and path spends none of the
  // budget on a shooting pass, so the sample count shows the rounds.
  auto r = run({"render", "-o", path("t.exr"), "--method", "path", "--width", "32", "--height",
                "32", "--time", "1.0", "--stats", path("t.json"), "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  auto stats = nlohmann::json::parse(test::slurp(path("t.json")));
  // More than the one-round minimum: the budget was used to add samples.
  EXPECT_GT(stats["samples_per_pixel"]["value"].get<double>(), 4);
  EXPECT_TRUE(fs::exists(path("t.exr")));
}

// Progressive pm under --time sizes the passes whose flags were not given (docs/pm.md): here
// --photons is given and kept, the caustic count and spp are chosen (the default scene's
// caustic map runs); the JSON records them. Able to fail: a given count resized, or the
// flags not wired to the rule (every size as the defaults: 100000 caustic photons, 16 spp).
TEST_F(CliRender, TimedPmSizesThePassesNotGiven) {
  auto r = run({"render", "-o", path("t.exr"), "--method", "pm", "--width", "16", "--height", "16",
                "--time", "1", "--photons", "4000", "--stats", path("t.json"), "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  auto stats = nlohmann::json::parse(test::slurp(path("t.json")));
  EXPECT_EQ(stats["pm.pass_global_photons"]["value"].get<double>(), 4000);
  EXPECT_EQ(stats["pm.pass_caustic_photons"]["value"].get<double>(), 10000);
  EXPECT_EQ(stats["pm.pass_spp"]["value"].get<double>(), 4);
  EXPECT_EQ(stats["pm.pass_size"], "chosen for the time budget (docs/pm.md)");
  r = run({"render",
           "-o",
           path("t.exr"),
           "--method",
           "pm",
           "--width",
           "16",
           "--height",
           "16",
           "--time",
           "1",
           "--photons",
           "4000",
           "--caustic-photons",
           "3000",
           "--spp",
           "2",
           "--stats",
           path("t.json"),
           "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  stats = nlohmann::json::parse(test::slurp(path("t.json")));
  EXPECT_EQ(stats["pm.pass_caustic_photons"]["value"].get<double>(), 3000);
  EXPECT_EQ(stats["pm.pass_spp"]["value"].get<double>(), 2);
  EXPECT_EQ(stats["pm.pass_size"], "as given");
}

TEST_F(CliRender, ThreadsAndSeedGiveIdenticalImages) {
  std::vector<std::string> base = {"render", "--width", "24",     "--height", "24",
                                   "--spp",  "3",       "--seed", "9",        "-q"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_EQ(run(with({"-o", path("a.exr"), "--threads", "1"})).status, 0);
  ASSERT_EQ(run(with({"-o", path("b.exr"), "--threads", "2"})).status, 0);
  Image a = read_image(path("a.exr")), b = read_image(path("b.exr"));
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_TRUE(a.pixels == b.pixels);
}

TEST_F(CliRender, TraversalIsChosenAndRecorded) {
  for (const char* mode : {"robust", "fast"}) {
    auto r = run({"render", "-o", path("t.exr"), "--method", "path", "--width", "16", "--height",
                  "16", "--spp", "1", "--traversal", mode, "--stats", path("t.json"), "-q"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(test::slurp(path("t.json")))["traversal"], mode);
  }
}

TEST_F(CliRender, HelpDocumentsEveryFlag) {
  auto r = run({"render", "--help"});
  EXPECT_EQ(r.status, 0);
  std::string out = test::slurp(dir_ / "stdout");
  for (const char* flag : {"--output", "--method", "--width", "--height", "--spp", "--time",
                           "--max-depth", "--sampler", "--seed", "--threads", "--traversal",
                           "--camera", "--preview", "--stats", "--aov"})
    EXPECT_NE(out.find(flag), std::string::npos) << flag;
  EXPECT_NE(out.find("default"), std::string::npos);
  auto top = run({"--help"});
  EXPECT_EQ(top.status, 0);
  EXPECT_NE(test::slurp(dir_ / "stdout").find("render"), std::string::npos);
}

TEST_F(CliRender, CameraByNameAndAspect) {
  auto bad = run({"render", "-o", path("c.exr"), "--camera", "nope", "--width", "8", "-q"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("no camera named 'nope'"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(path("c.exr")));
  auto good = run(
      {"render", "-o", path("c.exr"), "--camera", "camera", "--width", "10", "--spp", "1", "-q"});
  ASSERT_EQ(good.status, 0) << good.err;
  Image img = read_image(path("c.exr"));
  EXPECT_EQ(img.width, 10);
  EXPECT_EQ(img.height, 10);  // the default scene's camera has aspectRatio 1
}

// The largest image accepted (16384 x 16384, 80 bytes a film pixel) either renders or fails at
// once, before any work, with one line naming the memory it needs. CAUSTIC_MEMORY_LIMIT stands
// in for a machine with 1 GB available.
TEST_F(CliRender, ImageTooLargeForMemoryFailsAtOnce) {
  ASSERT_EQ(setenv("CAUSTIC_MEMORY_LIMIT", "1000000000", 1), 0);
  auto r = run({"render", "-o", path("big.exr"), "--width", "16384", "--height", "16384", "-q"});
  unsetenv("CAUSTIC_MEMORY_LIMIT");
  EXPECT_EQ(r.status, 2) << r.err;
  const auto lines = r.err_lines();
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_NE(lines[0].find("a 16384 x 16384 film needs "), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(" GB of memory; 1.0 GB are available"), std::string::npos) << lines[0];
  EXPECT_FALSE(fs::exists(path("big.exr")));
}

}  // namespace
}  // namespace caustic
