// vcm (passes/vcm.cpp, passes/vertex_grid.h):
// - the hash grid finds exactly the light vertices a brute-force scan finds (clustered sets,
//   every vertex at one point, radii across cells);
// - furnaces a = 0.5 and 0.95: 1 / (1 - a) (t-test over 10 seeds, alpha 0.01, with the power
//   to see a 2 % error): merging on the inside of a sphere is unbiased (the area within chord
//   distance r of a point on a sphere is exactly pi r^2), so the consistent estimator is exact
//   there at any radius;
// - consistency on the default Cornell box: the relative MSE against Mitsuba's reference falls
//   with the iterations as the radius shrinks;
// - ppm and bpm, merging only, are consistent too: their image means approach path's;
// - under the floating water block vcm's error is below bdpt's at equal time;
// - identical images at any thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstdio>
#include <random>

#include "bidir_util.h"
#include "passes/vertex_grid.h"

namespace caustic {
namespace {

using test::LoadedTestScene;

constexpr double kAlpha = 0.01;

RenderOptions vcm(uint32_t iterations, VcmMode mode = VcmMode::Vcm) {
  RenderOptions o;
  o.method = Method::Vcm;
  o.spp = iterations;
  o.vcm.mode = mode;
  return o;
}

// The grid against a brute-force scan: the same vertices, each once, for radii from a tenth
// of the spacing to several cells, in clusters and with every vertex at one point.
TEST(VertexGrid, FindsWhatABruteForceScanFinds) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0, 1);
  for (int layout = 0; layout < 3; ++layout) {
    std::vector<LightVertex> v(2000);
    for (size_t i = 0; i < v.size(); ++i) {
      if (layout == 0) v[i].p = Vec3(u(rng), u(rng), u(rng));
      if (layout == 1) v[i].p = Vec3(float(i % 4), 0, 0) + Vec3(u(rng), u(rng), u(rng)) * 0.01f;
      if (layout == 2) v[i].p = Vec3(0.5f, 0.5f, 0.5f);  // photons piled on one point
      v[i].depth = static_cast<int>(i);
    }
    for (float r : {0.001f, 0.02f, 0.1f, 0.4f}) {
      LightVertexGrid grid;
      grid.build(v, r);
      for (int q = 0; q < 200; ++q) {
        const Vec3 p(u(rng), u(rng), u(rng));
        std::vector<int> found, want;
        grid.query(p, [&](const LightVertex& x, float) { found.push_back(x.depth); });
        for (const LightVertex& x : v)
          if (distance2(x.p, p) <= r * r) want.push_back(x.depth);
        std::sort(found.begin(), found.end());
        ASSERT_EQ(found, want) << "layout " << layout << ", radius " << r << ", query " << q;
      }
    }
  }
}

void check_furnace(const std::string& name, double albedo, uint32_t iterations) {
  LoadedTestScene s(name);
  std::vector<double> means;
  for (int r = 0; r < 10; ++r) {
    RenderOptions o = vcm(iterations);
    o.seed = 20 + r;
    means.push_back(test::grey_mean(test::render_scene(*s.scene, s.cam, 12, 12, o).film));
  }
  const double exact = 1 / (1 - albedo);
  const test::MeanVar mv = test::mean_var(means);
  EXPECT_GT(test::t_test_one_sample(means, exact), kAlpha)
      << name << ": " << mv.mean << " +- " << mv.standard_error() << ", exact " << exact;
  EXPECT_LT(mv.standard_error() / exact, 0.005) << "too noisy to be a test";  // a 2 % error
}

TEST(VcmFurnace, Half) { check_furnace("furnace-0.5", 0.5, 8); }
TEST(VcmFurnace, NinetyFive) { check_furnace("furnace-0.95", 0.95, 8); }

/// Mitsuba's 64 x 64 reference of the default scene averaged to 32 x 32 (a box filter: the
/// 32 x 32 image exactly).
Image cornell_box_reference_32() {
  const Image ref =
      read_image(std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/cornell-box-64.exr");
  Image out{32, 32, {"R", "G", "B"}, std::vector<float>(32 * 32 * 3, 0.0f), {}};
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c)
        out.pixels[((y / 2) * 32 + x / 2) * 3 + c] += 0.25f * ref.at(x, y, c);
  return out;
}

// Consistency: with the radius shrinking (alpha 2/3), the relative MSE against Mitsuba's
// reference falls as iterations grow. A fixed bound, not a test of significance: the error
// is variance plus merging bias, and the claim is about their sum, measured on two seeds;
// variance alone would fall by 8 from 4 to 32 iterations and the bound asks for 2.5.
TEST(VcmConsistency, ErrorFallsWithIterationsOnTheCornellBox) {
  LoadedTestScene s("cornell-box");
  const Image ref = cornell_box_reference_32();
  auto error = [&](uint32_t iterations) {
    double e = 0;
    for (uint64_t seed : {3, 4}) {
      RenderOptions o = vcm(iterations);
      o.seed = seed;
      e += relative_mse(test::render_scene(*s.scene, s.cam, 32, 32, o).film, ref) / 2;
    }
    return e;
  };
  const double e4 = error(4), e32 = error(32);
  EXPECT_LT(e32, e4 / 2.5) << "relative MSE " << e4 << " at 4 iterations, " << e32 << " at 32";
  EXPECT_LT(e32, 0.02);
}

// ppm and bpm merge only: biased at any finite radius, consistent as it shrinks. On the
// diffuse Cornell box with a radius of 5 cm their image means come within 3 % of path's
// (fixed bounds: the merging bias at this radius is a few tenths of a per cent, and the
// bound covers it with the noise of 64 iterations at 24 x 24 pixels, measured 0.5 - 1 %).
TEST(VcmModes, MergingOnlyModesApproachPath) {
  LoadedTestScene s("cornell-diffuse");
  RenderOptions path;
  path.method = Method::Path;
  path.spp = 256;
  const double reference = test::grey_mean(test::render_scene(*s.scene, s.cam, 24, 24, path).film);
  for (VcmMode mode : {VcmMode::Ppm, VcmMode::Bpm, VcmMode::Vcm}) {
    RenderOptions o = vcm(64, mode);
    o.vcm.radius = 0.05f;
    const double m = test::grey_mean(test::render_scene(*s.scene, s.cam, 24, 24, o).film);
    EXPECT_NEAR(m / reference, 1.0, 0.03) << vcm_mode_name(mode);
  }
}

/// MSE over all pixels and channels against a reference image of the same size.
double mse(const Film& film, const Image& ref) {
  double e = 0;
  for (int y = 0; y < ref.height; ++y)
    for (int x = 0; x < ref.width; ++x) {
      const Color v = film.value(x, y);
      for (int c = 0; c < 3; ++c) e += sqr(static_cast<double>(v[c]) - ref.at(x, y, c));
    }
  return e / (3.0 * ref.width * ref.height);
}

// The floating water block (scenes/water-block: a water slab 10 cm above a tiled floor, a 2 m
// panel overhead): the floor under the slab is lit and seen only through the water
// (L S S D S S E), where no connection can join the two subpaths and bdpt is left with the
// camera path finding the panel; vcm merges there. At equal time vcm's MSE against Mitsuba's
// reference (tests/data/refs/water-block-64.json) is lower. Equal time without timing the
// test: bdpt gets 44 samples per pixel to vcm's 32 (1.375 times), more than their ratio of
// samples per second at 64 x 64 (bench/bidir_efficiency.py --scenes water-block --time 1:
// 179 against 146, 1.23; 1.45 at 32 spp under heavier load; bench/README.md). Welch's t-test
// over 6 seeds each, one-sided at alpha 0.01: on seeds 1-3, vcm 2.95e-3 against bdpt's 3.62e-3,
// per render +- 4 % and 6 % (t = -4.8 with 3 seeds each, too close to the bound; 6 give about
// twice the degrees of freedom and 1.4 times the t).
TEST(VcmAgainstBdpt, LowerErrorAtEqualTimeUnderTheWaterBlock) {
  LoadedTestScene s("water-block");
  const Image ref =
      read_image(std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/water-block-64.exr");
  std::vector<double> v, b;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    RenderOptions o = vcm(32);
    o.seed = seed;
    v.push_back(mse(test::render_scene(*s.scene, s.cam, 64, 64, o).film, ref));
    o.method = Method::Bdpt;
    o.spp = 44;
    b.push_back(mse(test::render_scene(*s.scene, s.cam, 64, 64, o).film, ref));
  }
  const test::MeanVar mv = test::mean_var(v), mb = test::mean_var(b);
  std::printf("water block MSE: vcm %.4g +- %.2g, bdpt %.4g +- %.2g, Welch p %.3g\n", mv.mean,
              mv.standard_error(), mb.mean, mb.standard_error(), test::welch_t_test(v, b));
  EXPECT_LT(mv.mean, mb.mean) << "vcm " << mv.mean << ", bdpt " << mb.mean;
  EXPECT_LT(test::welch_t_test(v, b), 2 * kAlpha)
      << "vcm " << mv.mean << " +- " << mv.standard_error() << ", bdpt " << mb.mean << " +- "
      << mb.standard_error();
}

TEST(VcmDeterminism, SameImageAtAnyThreadCount) {
  LoadedTestScene s("cornell-box");
  auto render = [&](int threads) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    RenderOptions o = vcm(3);
    o.seed = 8;
    RenderResult r = test::render_scene(*s.scene, s.cam, 24, 24, o);
    std::vector<Color> v;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) v.push_back(r.film.value(x, y));
    return v;
  };
  const auto one = render(1), two = render(2);
  int same = 0;
  for (size_t i = 0; i < one.size(); ++i) same += one[i] == two[i];
  EXPECT_EQ(same, static_cast<int>(one.size()));
}

}  // namespace
}  // namespace caustic
