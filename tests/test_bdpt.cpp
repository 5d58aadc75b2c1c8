// bdpt (passes/bdpt.cpp, passes/bidir.h) against exact answers, against path and light, and
// strategy by strategy:
// - furnaces a = 0.5 and 0.95: 1 / (1 - a) (one-sample t-test over 10 seeds, alpha 0.01, with
//   the power to see a 2 % error);
// - per-block agreement with path on cornell-box, cornell-diffuse, glossy and veach-mis
//   (Welch's t-test per block and channel over repeats, alpha 0.01 Sidak over the blocks);
// - the t = 1 strategies alone (the strategy images' light-tracing share, unweighted) agree
//   with the light tracer per block;
// - every (s, t) strategy alone, unweighted, agrees with path restricted to its path length,
//   and for each length the weighted strategies sum to the image's share of that length;
// - images are identical at any thread count, and vcm --vcm-mode bpt is bdpt's estimator.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>

#include "bidir_util.h"
#include "passes/strategy_images.h"

namespace caustic {
namespace {

using test::LoadedTestScene;

constexpr double kAlpha = 0.01;

RenderOptions bdpt(uint32_t spp) {
  RenderOptions o;
  o.method = Method::Bdpt;
  o.spp = spp;
  return o;
}

void check_furnace(const std::string& name, double albedo, int size, uint32_t spp) {
  LoadedTestScene s(name);
  std::vector<double> means;
  for (int r = 0; r < 10; ++r) {
    RenderOptions o = bdpt(spp);
    o.seed = 100 + r;
    means.push_back(test::grey_mean(test::render_scene(*s.scene, s.cam, size, size, o).film));
  }
  const double exact = 1 / (1 - albedo);
  const test::MeanVar mv = test::mean_var(means);
  EXPECT_GT(test::t_test_one_sample(means, exact), kAlpha)
      << name << ": " << mv.mean << " +- " << mv.standard_error() << ", exact " << exact;
  // Power: the test resolves a 2 % error (so a factor of two cannot pass).
  EXPECT_LT(mv.standard_error() / exact, 0.005) << "too noisy to be a test";
}

TEST(BdptFurnace, Half) { check_furnace("furnace-0.5", 0.5, 8, 16); }
TEST(BdptFurnace, NinetyFive) { check_furnace("furnace-0.95", 0.95, 12, 16); }

/// bdpt against path per block of b x b pixels of a w x h render. Many repeats of few samples:
/// bdpt's block means are skewed (rare bright connections), and Welch's test needs the
/// repeats to see the spread.
void check_against_path(const std::string& name, int w, int h, int b, uint32_t bdpt_spp,
                        uint32_t path_spp, int repeats, double resolution) {
  LoadedTestScene s(name);
  RenderOptions path;
  path.method = Method::Path;
  path.spp = path_spp;
  const auto a = test::block_means(s, w, h, b, bdpt(bdpt_spp), repeats, 10);
  const auto p = test::block_means(s, w, h, b, path, repeats, 50);
  EXPECT_GT(test::expect_blocks_agree(a, p, kAlpha, resolution, name), 10);
}

TEST(BdptAgainstPath, CornellDiffuse) {
  check_against_path("cornell-diffuse", 32, 32, 8, 4, 8, 16, 0.1);
}
TEST(BdptAgainstPath, CornellBox) { check_against_path("cornell-box", 32, 32, 8, 8, 32, 16, 0.1); }
TEST(BdptAgainstPath, Glossy) { check_against_path("glossy", 32, 24, 8, 16, 48, 16, 0.1); }
TEST(BdptAgainstPath, VeachMis) { check_against_path("veach-mis", 32, 24, 8, 16, 48, 16, 0.1); }

// Point, spot and directional lights and the environment (delta lights: no strategy may hit
// them, and emission starts at a delta position or direction): the diffuse Cornell box lit by
// all of them besides its area light, with the open front showing the environment. And the
// glass furnace: light through glass, exactly 2 everywhere.
TEST(BdptAgainstPath, PunctualLightsAndEnvironment) {
  LoadedTestScene s("cornell-diffuse");
  SceneData lit = test::with_punctual_lights(s.data);
  s.scene = std::make_unique<Scene>(std::move(lit));
  RenderOptions path;
  path.method = Method::Path;
  path.spp = 16;
  const auto a = test::block_means(s, 32, 32, 8, bdpt(8), 16, 30);
  const auto p = test::block_means(s, 32, 32, 8, path, 16, 70);
  EXPECT_GT(test::expect_blocks_agree(a, p, kAlpha, 0.1, "punctual lights"), 40);
}

TEST(BdptFurnace, ThroughGlass) {
  LoadedTestScene s("furnace-glass");
  std::vector<double> centre;
  for (int r = 0; r < 10; ++r) {
    RenderOptions o = bdpt(8);
    o.seed = 40 + r;
    const RenderResult res = test::render_scene(*s.scene, s.cam, 24, 24, o);
    double c = 0;
    for (int ch = 0; ch < 3; ++ch) c += test::block_mean(res.film, 8, 8, 8, 8, ch) / 3;
    centre.push_back(c);
  }
  const test::MeanVar mc = test::mean_var(centre);
  EXPECT_GT(test::t_test_one_sample(centre, 2.0), kAlpha)
      << "through glass: " << mc.mean << " +- " << mc.standard_error();
  EXPECT_LT(mc.standard_error() / 2.0, 0.005) << "too noisy to be a test";
}

// Against an independent renderer where bdpt matters most: scenes/small-light (a 1 cm light
// facing the ceiling, so that everything seen is lit indirectly) and Mitsuba 3's light tracer's
// reference (tests/data/refs/small-light-64.json: 64 x 64, 32768 paths per pixel, noise RMSE
// 8.3e-4, a per-block noise of 5e-5 against the block means' spread of ~5e-3 here, so it is
// left out). Blocks of 16 x 16 pixels (per-pixel comparisons would also see how the two
// renderers assign light-traced paths at silhouettes, docs/bidirectional.md): one-sample
// t-test per block and channel over 8 seeds, alpha 0.01 Sidak over the 48; power: a block's
// standard error averages below 1/3.5 of 5 % of its mean.
TEST(BdptAgainstMitsuba, SmallLight) {
  LoadedTestScene s("small-light");
  const Image ref =
      read_image(std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/small-light-64.exr");
  const auto blocks = test::block_means(s, 64, 64, 16, bdpt(8), 8, 900);
  const double level = test::sidak(kAlpha, static_cast<int>(blocks.size()));
  double relative = 0;
  for (size_t k = 0; k < blocks.size(); ++k) {
    const int bx = static_cast<int>(k / 3) % 4 * 16, by = static_cast<int>(k / 3) / 4 * 16;
    double want = 0;
    for (int y = by; y < by + 16; ++y)
      for (int x = bx; x < bx + 16; ++x) want += ref.at(x, y, static_cast<int>(k % 3)) / 256;
    const test::MeanVar m = test::mean_var(blocks[k]);
    EXPECT_GT(test::t_test_one_sample(blocks[k], want), level)
        << "block " << k / 3 << " channel " << k % 3 << ": " << m.mean << " +- "
        << m.standard_error() << ", Mitsuba " << want;
    relative += m.standard_error() / want / blocks.size();
  }
  EXPECT_LT(relative, 0.05 / 3.5) << "too noisy to be a test";
}

/// A bdpt render of the diffuse Cornell box with strategy images of paths up to depth 3.
RenderResult strategies_render(const LoadedTestScene& s, uint32_t spp, uint64_t seed) {
  RenderOptions o = bdpt(spp);
  o.max_depth = 3;
  o.bdpt.strategy_images = true;
  o.bdpt.strategy_depth = 3;
  o.seed = seed;
  return test::render_scene(*s.scene, s.cam, 32, 32, o);
}

double image_channel_mean(const Image& img, int c) {
  double m = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) m += img.at(x, y, c);
  return m / (img.width * img.height);
}

// The light-tracing strategies (t = 1) alone, unweighted, are the light tracer: their sum over
// path lengths 0..3 equals `light` with --max-depth 3, block by block.
TEST(BdptStrategies, LightTracingStrategiesAreTheLightTracer) {
  LoadedTestScene s("cornell-diffuse");
  constexpr int kW = 32, kB = 8, kRepeats = 12;
  std::vector<std::vector<double>> t1((kW / kB) * (kW / kB) * 3);
  for (int r = 0; r < kRepeats; ++r) {
    const RenderResult res = strategies_render(s, 8, 200 + r);
    size_t k = 0;
    for (int by = 0; by < kW; by += kB)
      for (int bx = 0; bx < kW; bx += kB)
        for (int c = 0; c < 3; ++c) {
          double sum = 0;
          for (const StrategyImage& img : res.strategies)
            if (img.t == 1)
              for (int y = by; y < by + kB; ++y)
                for (int x = bx; x < bx + kB; ++x) sum += img.unweighted.at(x, y, c);
          t1[k++].push_back(sum / (kB * kB));
        }
  }
  RenderOptions light;
  light.method = Method::Light;
  light.spp = 16;
  light.max_depth = 3;
  const auto l = test::block_means(s, kW, kW, kB, light, kRepeats, 300);
  EXPECT_GT(test::expect_blocks_agree(t1, l, kAlpha, 0.1, "t = 1 against light"), 40);
}

/// The strategy images' channel-averaged means of `repeats` renders, per strategy, with their
/// (s, t), and per path length the sum of the weighted strategies.
struct StrategyMeans {
  std::vector<std::pair<int, int>> st;
  std::vector<std::vector<double>> alone;     // per strategy, over repeats
  std::vector<std::vector<double>> weighted;  // per path length, over repeats
};
StrategyMeans strategy_means(const LoadedTestScene& s, int size, uint32_t spp, int repeats,
                             uint64_t seed0) {
  StrategyMeans m;
  for (int r = 0; r < repeats; ++r) {
    RenderOptions o = bdpt(spp);
    o.max_depth = 3;
    o.bdpt.strategy_images = true;
    o.bdpt.strategy_depth = 3;
    o.seed = seed0 + r;
    const RenderResult res = test::render_scene(*s.scene, s.cam, size, size, o);
    if (m.st.empty()) {
      for (const StrategyImage& img : res.strategies) m.st.emplace_back(img.s, img.t);
      m.alone.resize(m.st.size());
      m.weighted.resize(4);
    }
    std::array<double, 4> sums{};
    for (size_t i = 0; i < res.strategies.size(); ++i) {
      const StrategyImage& img = res.strategies[i];
      double a = 0, w = 0;
      for (int c = 0; c < 3; ++c) {
        a += image_channel_mean(img.unweighted, c) / 3;
        w += image_channel_mean(img.weighted, c) / 3;
      }
      m.alone[i].push_back(a);
      sums[img.s + img.t - 2] += w;
    }
    for (int k = 0; k < 4; ++k) m.weighted[k].push_back(sums[k]);
  }
  return m;
}

std::string strategy_name(std::pair<int, int> st) {
  return "(s, t) = (" + std::to_string(st.first) + ", " + std::to_string(st.second) + ")";
}

// Every (s, t) strategy alone, without its MIS weight, is unbiased for the paths it can make.
// Inside the a = 0.5 furnace every strategy can make every path, and the paths of k scattering
// events bring exactly a^k (what path restricted to that length computes); a sphere's inside
// also keeps the unweighted connections' geometric term bounded (cos cos / d^2 = 1 / (4 R^2)),
// so their variance is finite. One-sample t-test per strategy over 16 seeds (alpha 0.01 Sidak
// over the 14 strategies of lengths 0..3; a strategy without variance, the camera path's
// emission, must be exact to 1e-5), and each resolves a 5 % error at 3.5 sigma. The weighted
// strategies of each length sum to a^k too.
TEST(BdptStrategies, EachStrategyAloneIsExactInTheFurnace) {
  LoadedTestScene s("furnace-0.5");
  const StrategyMeans m = strategy_means(s, 16, 24, 16, 600);
  ASSERT_EQ(m.st.size(), 14u);
  const double level = test::sidak(kAlpha, 14 + 4);
  auto expect_exact = [&](const std::vector<double>& v, double exact, const std::string& what) {
    const test::MeanVar x = test::mean_var(v);
    if (x.standard_error() == 0) {
      EXPECT_NEAR(x.mean, exact, 1e-5 * exact) << what;
      return;
    }
    EXPECT_GT(test::t_test_one_sample(v, exact), level)
        << what << ": " << x.mean << " +- " << x.standard_error() << ", exact " << exact;
    EXPECT_LT(x.standard_error(), 0.05 * exact / 3.5) << what << ": too noisy to be a test";
  };
  for (size_t i = 0; i < m.st.size(); ++i)
    expect_exact(m.alone[i], std::pow(0.5, m.st[i].first + m.st[i].second - 2),
                 strategy_name(m.st[i]));
  for (int k = 0; k < 4; ++k)
    expect_exact(m.weighted[k], std::pow(0.5, k), "weighted sum of length " + std::to_string(k));
}

// The same against path on the diffuse Cornell box: path's share of paths of exactly k
// scattering events is the difference of two path renders with the same seed at --max-depth k
// and k - 1 (the same random numbers: exactly the length-k contributions of the same paths);
// for k = 1, path at --max-depth 1 minus the emitter seen directly ((0, 2), which only the
// camera ray decides). Compared: the weighted sums of each length and, alone, the strategies
// that end at a light or at the camera (s = 1 and t = 1; s = 0 at length 1). The interior
// connections alone are left to the furnace: here their geometric term cos cos / d^2 is
// unbounded where walls meet, and so is their variance; the camera path finding the light
// after two or three bounces alone is too noisy at this budget (the furnace tests it too). Welch's
// t-test, alpha 0.01 Sidak over all comparisons; each resolves a 10 % error at 3.5 sigma.
TEST(BdptStrategies, StrategiesAgreeWithPathOfTheirLength) {
  LoadedTestScene s("cornell-diffuse");
  constexpr int kRepeats = 14, kSize = 32;
  const StrategyMeans m = strategy_means(s, kSize, 16, kRepeats, 700);
  std::vector<std::vector<double>> share(4);
  const size_t emitter = StrategyImages::index(0, 2);
  for (int r = 0; r < kRepeats; ++r) {
    RenderOptions path;
    path.method = Method::Path;
    path.spp = 64;
    path.seed = 800 + r;
    std::vector<double> by_depth;
    for (int k = 1; k <= 3; ++k) {
      path.max_depth = k;
      by_depth.push_back(
          test::grey_mean(test::render_scene(*s.scene, s.cam, kSize, kSize, path).film));
    }
    share[1].push_back(by_depth[0] - m.alone[emitter][r]);
    share[2].push_back(by_depth[1] - by_depth[0]);
    share[3].push_back(by_depth[2] - by_depth[1]);
  }
  std::vector<std::pair<std::string, size_t>> compared;  // strategy name, index (or length)
  for (size_t i = 0; i < m.st.size(); ++i) {
    const auto [st, tt] = m.st[i];
    const int k = st + tt - 2;
    if (k >= 1 && ((st == 0 && k == 1) || st == 1 || tt == 1))
      compared.emplace_back(strategy_name(m.st[i]), i);
  }
  const double level = test::sidak(kAlpha, static_cast<int>(compared.size()) + 3);
  auto expect_same = [&](const std::vector<double>& a, const std::vector<double>& b,
                         const std::string& what) {
    const test::MeanVar x = test::mean_var(a), y = test::mean_var(b);
    EXPECT_GT(test::welch_t_test(a, b), level)
        << what << ": " << x.mean << " +- " << x.standard_error() << " against path's " << y.mean
        << " +- " << y.standard_error();
    EXPECT_LT(std::hypot(x.standard_error(), y.standard_error()), 0.1 * y.mean / 3.5)
        << what << ": too noisy to be a test";
  };
  for (const auto& [name, i] : compared)
    expect_same(m.alone[i], share[m.st[i].first + m.st[i].second - 2], name);
  for (int k = 1; k <= 3; ++k)
    expect_same(m.weighted[k], share[k], "weighted sum of length " + std::to_string(k));
}

// Same seed, same image at one and two threads (splats merged in tile order); another seed,
// another image. vcm --vcm-mode bpt is bdpt's estimator: at one sample per pixel (one
// iteration) it is the same image bit for bit, and close to it at more (splats summed in
// another order).
TEST(BdptDeterminism, SameImageAtAnyThreadCountAndVcmBptIsBdpt) {
  LoadedTestScene s("cornell-box");
  auto render = [&](Method m, uint32_t spp, uint64_t seed, int threads) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    RenderOptions o = bdpt(spp);
    o.method = m;
    o.vcm.mode = VcmMode::Bpt;
    o.seed = seed;
    RenderResult r = test::render_scene(*s.scene, s.cam, 24, 24, o);
    std::vector<Color> v;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) v.push_back(r.film.value(x, y));
    return v;
  };
  const auto one = render(Method::Bdpt, 2, 5, 1), two = render(Method::Bdpt, 2, 5, 2);
  const auto other = render(Method::Bdpt, 2, 6, 2);
  int same = 0, differ = 0;
  for (size_t i = 0; i < one.size(); ++i) {
    same += one[i] == two[i];
    differ += !(one[i] == other[i]);
  }
  EXPECT_EQ(same, static_cast<int>(one.size()));
  EXPECT_GT(differ, static_cast<int>(one.size()) / 2);
  const auto b1 = render(Method::Bdpt, 1, 9, 2), v1 = render(Method::Vcm, 1, 9, 2);
  const auto b3 = render(Method::Bdpt, 3, 9, 2), v3 = render(Method::Vcm, 3, 9, 1);
  int equal = 0;
  double worst = 0;
  for (size_t i = 0; i < b1.size(); ++i) {
    equal += b1[i] == v1[i];
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::fabs(double(b3[i][c]) - v3[i][c]) /
                                  std::max(1e-3, std::fabs(double(b3[i][c]))));
  }
  EXPECT_EQ(equal, static_cast<int>(b1.size()));
  EXPECT_LT(worst, 1e-5);
}

}  // namespace
}  // namespace caustic
