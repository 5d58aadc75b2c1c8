// mlt (passes/mlt.cpp, passes/mlt_sampler.h):
// - primary sample space: a rejected proposal restores every value it changed; small steps
//   move a value by a Gaussian of deviation sigma (z-tests on mean and variance), large steps
//   and never-read values are uniform (chi-square over 16 bins), alpha 0.01 Sidak;
// - furnaces a = 0.5 and 0.95: 1 / (1 - a) (t-test over 8 seeds, alpha 0.01, with the power
//   to see a 2 % error);
// - agreement with path on the diffuse Cornell box per block, after the bootstrap (Welch over
//   seeds, alpha 0.01 Sidak over the blocks; the start-up bias is below the test's 10 %
//   resolution at this budget, docs/bidirectional.md);
// - chains deterministic per seed: the same image at one and two threads, another with
//   another seed; a scene without light renders black.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "bidir_util.h"
#include "passes/mlt_sampler.h"

namespace caustic {
namespace {

using test::LoadedTestScene;

constexpr double kAlpha = 0.01;

TEST(PrimarySampleSpace, RejectRestoresAndStepsHaveTheirDistributions) {
  PrimarySampleSpace space(0.01f, 0.0f, 5);
  std::vector<float> start;
  space.start(0, 0, 0);
  for (int d = 0; d < 8; ++d) start.push_back(space.next_1d());
  // Small steps, rejected: the state comes back exactly.
  for (int i = 0; i < 100; ++i) {
    space.begin_proposal();
    space.start(0, 0, 0);
    for (int d = 0; d < 8; ++d) space.next_1d();
    space.reject();
  }
  space.start(0, 0, 0);
  for (int d = 0; d < 8; ++d) EXPECT_EQ(space.next_1d(), start[d]) << "dimension " << d;
  // One accepted small step: displacements (wrapped to [-1/2, 1/2)) ~ N(0, sigma^2).
  std::vector<double> moves;
  PrimarySampleSpace walk(0.01f, 0.0f, 9);
  walk.start(0, 0, 0);
  for (int i = 0; i < 20000; ++i) {
    const float before = walk.next_1d();
    walk.begin_proposal();
    walk.start(0, 0, 0);
    double m = walk.next_1d() - before;
    m -= std::round(m);
    moves.push_back(m);
    walk.accept();
    walk.start(0, 0, 0);
  }
  const test::MeanVar mv = test::mean_var(moves);
  const double n = static_cast<double>(moves.size()), s2 = 0.01 * 0.01;
  const double level = test::sidak(kAlpha, 4);
  EXPECT_GT(test::z_two_sided_p(mv.mean / std::sqrt(s2 / n)), level) << mv.mean;
  EXPECT_GT(test::z_two_sided_p((mv.var - s2) / (s2 * std::sqrt(2 / n))), level) << mv.var;
  // Large steps and never-read dimensions: uniform.
  PrimarySampleSpace large(0.01f, 1.0f, 11);
  std::vector<double> bins_large(16, 0), bins_new(16, 0), expected(16, 20000 / 16.0);
  for (int i = 0; i < 20000; ++i) {
    large.begin_proposal();
    large.start(0, 0, 0);
    bins_large[static_cast<int>(large.next_1d() * 16)] += 1;
    large.seek(100 + i);
    bins_new[static_cast<int>(large.next_1d() * 16)] += 1;
    large.accept();
  }
  EXPECT_GT(test::chi_square(bins_large, expected).p_value, level);
  EXPECT_GT(test::chi_square(bins_new, expected).p_value, level);
}

// A preset value (the bootstrap's stratified film position) is what the first read gives, a
// rejected proposal brings it back, and an accepted small step moves it.
TEST(PrimarySampleSpace, PresetValuesAreTheStartingState) {
  PrimarySampleSpace space(0.01f, 0.0f, 3);
  space.preset(0, 0.25f);
  space.preset(1, 0.75f);
  auto read = [&] {
    space.start(0, 0, 0);
    return space.next_2d();
  };
  Vec2 v = read();
  EXPECT_EQ(v.x, 0.25f);
  EXPECT_EQ(v.y, 0.75f);
  space.begin_proposal();
  v = read();
  EXPECT_NE(v.x, 0.25f);
  EXPECT_LT(std::fabs(v.x - 0.25f), 0.1f);  // a small step: sigma 0.01
  space.reject();
  v = read();
  EXPECT_EQ(v.x, 0.25f);
  EXPECT_EQ(v.y, 0.75f);
  space.begin_proposal();
  const Vec2 moved = read();
  space.accept();
  v = read();
  EXPECT_EQ(v.x, moved.x);
  EXPECT_EQ(v.y, moved.y);
}

RenderOptions mlt(uint32_t mutations_per_pixel, uint32_t bootstrap = 4096) {
  RenderOptions o;
  o.method = Method::Mlt;
  o.spp = mutations_per_pixel;
  o.mlt.bootstrap = bootstrap;
  o.mlt.chains = 64;
  return o;
}

// In a furnace every sample's contributions are grey, so the image's mean is the bootstrap's
// estimate of b itself: the test is one of b, the normalisation (the chains' distribution of
// the image over the pixels is MltAgainstPath's).
void check_furnace(const std::string& name, double albedo, uint32_t bootstrap) {
  LoadedTestScene s(name);
  std::vector<double> means;
  for (int r = 0; r < 8; ++r) {
    RenderOptions o = mlt(2, bootstrap);
    o.seed = 30 + r;
    means.push_back(test::grey_mean(test::render_scene(*s.scene, s.cam, 8, 8, o).film));
  }
  const double exact = 1 / (1 - albedo);
  const test::MeanVar mv = test::mean_var(means);
  EXPECT_GT(test::t_test_one_sample(means, exact), kAlpha)
      << name << ": " << mv.mean << " +- " << mv.standard_error() << ", exact " << exact;
  EXPECT_LT(mv.standard_error() / exact, 0.005) << "too noisy to be a test";  // a 2 % error
}

TEST(MltFurnace, Half) { check_furnace("furnace-0.5", 0.5, 4096); }
TEST(MltFurnace, NinetyFive) { check_furnace("furnace-0.95", 0.95, 2600); }

TEST(MltAgainstPath, CornellDiffuse) {
  LoadedTestScene s("cornell-diffuse");
  RenderOptions path;
  path.method = Method::Path;
  path.spp = 16;
  const auto m = test::block_means(s, 32, 32, 8, mlt(32), 12, 40);
  const auto p = test::block_means(s, 32, 32, 8, path, 12, 90);
  EXPECT_GT(test::expect_blocks_agree(m, p, kAlpha, 0.1, "mlt against path"), 40);
}

TEST(MltDeterminism, ChainsAreDeterministicPerSeed) {
  LoadedTestScene s("cornell-box");
  auto render = [&](uint64_t seed, int threads) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    RenderOptions o = mlt(4, 2000);
    o.seed = seed;
    RenderResult r = test::render_scene(*s.scene, s.cam, 24, 24, o);
    std::vector<Color> v;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) v.push_back(r.film.value(x, y));
    return v;
  };
  const auto one = render(3, 1), two = render(3, 2), other = render(4, 2);
  int same = 0, differ = 0;
  for (size_t i = 0; i < one.size(); ++i) {
    same += one[i] == two[i];
    differ += !(one[i] == other[i]);
  }
  EXPECT_EQ(same, static_cast<int>(one.size()));
  EXPECT_GT(differ, static_cast<int>(one.size()) / 2);
}

TEST(MltHardCases, ASceneWithoutLightRendersBlack) {
  LoadedTestScene s("cornell-diffuse");
  SceneData dark = s.data;
  for (Material& m : dark.materials) m.emission = Color();
  Scene scene(std::move(dark));
  const RenderResult r = test::render_scene(scene, s.cam, 8, 8, mlt(4, 100));
  EXPECT_EQ(test::grey_mean(r.film), 0.0);
  EXPECT_EQ(r.stats.to_json()["mlt_b"]["value"].get<double>(), 0.0);
}

}  // namespace
}  // namespace caustic
