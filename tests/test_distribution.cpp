// distribution (passes/distribution.cpp):
// - furnaces: against the analytic truncated sum of a^k over k <= depth (t-test over 10
//   seeds, alpha 0.01, with the power to see a 2 % error);
// - agreement with path at the same --max-depth without Russian roulette, per block, on the
//   default Cornell box (glass and mirror: one ray at ideal specular vertices) and the glossy
//   plates (Welch's t-test per block, alpha 0.01 Sidak over the blocks);
// - the rays per pixel it reports stay within the estimate the --force rule uses, and that
//   rule asks for --force (with the ray count) where the estimate passes 1e11.
#include <gtest/gtest.h>

#include "bidir_util.h"
#include "passes/estimators.h"

namespace caustic {
namespace {

using test::LoadedTestScene;

constexpr double kAlpha = 0.01;

RenderOptions distribution(uint32_t spp, int depth, uint32_t branching = 4) {
  RenderOptions o;
  o.method = Method::Distribution;
  o.spp = spp;
  o.max_depth = depth;
  o.distribution.branching = branching;
  return o;
}

void check_furnace(const std::string& name, double albedo, int depth) {
  LoadedTestScene s(name);
  std::vector<double> means;
  for (int r = 0; r < 10; ++r) {
    RenderOptions o = distribution(2, depth);
    o.seed = 60 + r;
    means.push_back(test::grey_mean(test::render_scene(*s.scene, s.cam, 8, 8, o).film));
  }
  double exact = 0;
  for (int k = 0; k <= depth; ++k) exact += std::pow(albedo, k);
  const test::MeanVar mv = test::mean_var(means);
  EXPECT_GT(test::t_test_one_sample(means, exact), kAlpha)
      << name << ": " << mv.mean << " +- " << mv.standard_error() << ", exact " << exact;
  EXPECT_LT(mv.standard_error() / exact, 0.005) << "too noisy to be a test";
}

TEST(DistributionFurnace, HalfToDepthThree) { check_furnace("furnace-0.5", 0.5, 3); }
TEST(DistributionFurnace, NinetyFiveToDepthTwo) { check_furnace("furnace-0.95", 0.95, 2); }

/// distribution and path at --max-depth `depth`, path without roulette (rr_depth beyond the
/// depth), per block.
void check_against_path(const std::string& name, int depth, uint32_t spp, uint32_t path_spp) {
  LoadedTestScene s(name);
  RenderOptions path;
  path.method = Method::Path;
  path.spp = path_spp;
  path.max_depth = depth;
  path.rr_depth = depth + 1;
  const auto d = test::block_means(s, 32, 32, 8, distribution(spp, depth), 12, 10);
  const auto p = test::block_means(s, 32, 32, 8, path, 12, 50);
  EXPECT_GT(test::expect_blocks_agree(d, p, kAlpha, 0.1, name), 10);
}

TEST(DistributionAgainstPath, CornellBoxDepthThree) { check_against_path("cornell-box", 3, 4, 64); }
TEST(DistributionAgainstPath, GlossyDepthTwo) { check_against_path("glossy", 2, 16, 256); }

TEST(DistributionCost, RaysPerPixelAndTheForceRule) {
  LoadedTestScene s("cornell-diffuse");
  const RenderOptions o = distribution(1, 3);
  const RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  const double per_pixel = r.stats.to_json()["rays_per_pixel"]["value"].get<double>();
  EXPECT_GT(per_pixel, 20);  // the fan-out happened
  EXPECT_LE(per_pixel, distribution_rays_per_sample(4, 3));
  EXPECT_EQ(distribution_rays_per_sample(4, 3), 1 + 5 * 63 / 3.0);
  RenderOptions deep = distribution(16, 12);
  try {
    check_distribution_cost(deep, 512, 512);
    ADD_FAILURE() << "depth 12 at 512 x 512 did not ask for --force";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1.17e+14 rays"), std::string::npos) << e.what();
  }
  deep.distribution.force = true;
  EXPECT_NO_THROW(check_distribution_cost(deep, 512, 512));
  EXPECT_NO_THROW(check_distribution_cost(distribution(16, 4), 512, 512));
}

}  // namespace
}  // namespace caustic
