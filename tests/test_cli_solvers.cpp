// The command line of bdpt, vcm, mlt and distribution: bad values give exit status 2, one
// "caustic: error: " line naming the flag, and no output at all (not even the image);
// --strategy-images writes every strategy's EXRs and the contact sheet; distribution's
// --force rule names the estimated ray count; each method renders with its stats.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_util.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::CommandResult;
using test::run_caustic;

const char* kScene = "scenes/cornell-diffuse/cornell-diffuse.gltf";

class CliSolvers : public ::testing::Test {
 protected:
  CliSolvers() : out_("caustic-solvers-out"), capture_("caustic-solvers-capture") {}

  CommandResult render(std::vector<std::string> extra) {
    std::vector<std::string> args = {"render", kScene,     "-o", output(), "--width",
                                     "8",      "--height", "8",  "--spp",  "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_caustic(args, capture_.path());
  }
  std::string output() const { return (out_.path() / "out.exr").string(); }

  void expect_usage_error(const CommandResult& run, std::initializer_list<std::string> parts) {
    EXPECT_EQ(run.status, 2) << run.err;
    const std::vector<std::string> lines = run.err_lines();
    ASSERT_EQ(lines.size(), 1u) << "stderr:\n" << run.err;
    EXPECT_EQ(lines[0].rfind("caustic: error: ", 0), 0u) << lines[0];
    for (const std::string& p : parts)
      EXPECT_NE(lines[0].find(p), std::string::npos) << "missing '" << p << "' in\n" << lines[0];
    EXPECT_TRUE(fs::is_empty(out_.path())) << "the failed run left files behind";
  }

  test::TempDir out_, capture_;
};

TEST_F(CliSolvers, BadValuesAreOneErrorLine) {
  expect_usage_error(render({"--method", "distribution", "--branching", "0"}), {"--branching"});
  expect_usage_error(render({"--method", "mlt", "--large-step-probability", "2"}),
                     {"--large-step-probability"});
  expect_usage_error(render({"--method", "mlt", "--mutation-sigma", "0"}), {"--mutation-sigma"});
  expect_usage_error(render({"--method", "mlt", "--chains", "0"}), {"--chains"});
  expect_usage_error(render({"--method", "vcm", "--vcm-mode", "x"}),
                     {"--vcm-mode", "vcm, bpt, ppm or bpm"});
  expect_usage_error(render({"--method", "vcm", "--alpha", "1.5"}), {"--alpha"});
  expect_usage_error(render({"--method", "vcm", "--merge-radius", "-1"}), {"--merge-radius"});
  // A method's own flag with another method.
  expect_usage_error(render({"--method", "path", "--branching", "2"}),
                     {"--branching", "distribution"});
  expect_usage_error(render({"--method", "bdpt", "--vcm-mode", "bpt"}), {"--vcm-mode", "vcm"});
  expect_usage_error(
      render({"--method", "path", "--strategy-images", (out_.path() / "s").string()}),
      {"--strategy-images", "bdpt"});
  expect_usage_error(render({"--method", "distribution", "--max-depth", "-1"}),
                     {"--max-depth", "finite depth"});
}

TEST_F(CliSolvers, UnwritableStrategyImagesFolder) {
  // Its parent does not exist; a regular file stands where the folder would be.
  const std::string missing = (out_.path() / "no" / "such").string();
  expect_usage_error(render({"--method", "bdpt", "--strategy-images", missing}),
                     {"--strategy-images"});
  const fs::path file = capture_.path() / "a-file";
  std::ofstream(file) << "x";
  expect_usage_error(render({"--method", "bdpt", "--strategy-images", file.string()}),
                     {"--strategy-images", "not a folder"});
}

TEST_F(CliSolvers, DistributionAsksForForceWithTheRayCount) {
  expect_usage_error(render({"--method", "distribution", "--max-depth", "14", "--width", "256",
                             "--height", "256"}),
                     {"--force", "rays", "depth 14"});
}

TEST_F(CliSolvers, StrategyImagesAreWritten) {
  const fs::path dir = out_.path() / "strategies";
  const CommandResult r =
      render({"--method", "bdpt", "--max-depth", "2", "--strategy-images", dir.string(), "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(output()));
  for (int depth = 0; depth <= 2; ++depth)
    for (int s = 0; s <= depth + 1; ++s) {
      const std::string stem = "s" + std::to_string(s) + "-t" + std::to_string(depth + 2 - s);
      EXPECT_TRUE(fs::exists(dir / (stem + ".exr"))) << stem;
      EXPECT_TRUE(fs::exists(dir / (stem + "-weighted.exr"))) << stem;
    }
  EXPECT_FALSE(fs::exists(dir / "s0-t5.exr"));  // deeper than --max-depth
  EXPECT_TRUE(fs::exists(dir / "strategies.png"));
}

TEST_F(CliSolvers, EveryNewMethodRendersWithItsStats) {
  for (const char* m : {"bdpt", "vcm", "mlt", "distribution"}) {
    const fs::path stats = out_.path() / (std::string(m) + ".json");
    const CommandResult r =
        render({"--method", m, "--stats", stats.string(), "--bootstrap", "64", "-q"});
    if (std::string(m) != "mlt") {
      // --bootstrap belongs to mlt: the others refuse it.
      EXPECT_EQ(r.status, 2) << m;
      continue;
    }
    ASSERT_EQ(r.status, 0) << r.err;
  }
  for (const char* m : {"bdpt", "vcm", "mlt", "distribution"}) {
    const fs::path stats = out_.path() / (std::string(m) + ".json");
    const CommandResult r = render({"--method", m, "--stats", stats.string(), "-q"});
    ASSERT_EQ(r.status, 0) << m << ": " << r.err;
    const nlohmann::json j = nlohmann::json::parse(test::slurp(stats));
    EXPECT_EQ(j["method"].get<std::string>(), m);
    EXPECT_GT(j["rays"]["value"].get<double>(), 0) << m;
    EXPECT_EQ(j["nonfinite_samples"]["value"].get<double>(), 0) << m;
  }
}

}  // namespace
}  // namespace caustic
