// The progressive photon-mapping rules (photon/progressive.h) against hand-computed values,
// and the two renderers built on them, progressive pm (--passes, --alpha) and sppm: alpha = 1
// averaging to the one-pass expectation, the furnaces' exact answer, thread-count invariance,
// memory flat across passes.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "passes/pass_size.h"
#include "photon/progressive.h"
#include "render_util.h"
#include "stats.h"

namespace caustic {
namespace {

// r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1): with alpha = 2/3, passes 1..4 scale r_1^2 by
// 1, 5/6, 5/6 * 8/9 = 20/27, 20/27 * 11/12 = 55/81.
TEST(ProgressiveRadius, FollowsTheRecurrence) {
  const double a = 2.0 / 3.0;
  EXPECT_DOUBLE_EQ(progressive_radius2_scale(1, a), 1.0);
  EXPECT_NEAR(progressive_radius2_scale(2, a), 5.0 / 6.0, 1e-13);
  EXPECT_NEAR(progressive_radius2_scale(3, a), 20.0 / 27.0, 1e-13);
  EXPECT_NEAR(progressive_radius2_scale(4, a), 55.0 / 81.0, 1e-13);
  // The closed form equals the recurrence far out, and decays as i^(alpha - 1).
  double r2 = 1;
  for (uint64_t i = 1; i < 100000; ++i) r2 *= (i + a) / (i + 1);
  EXPECT_NEAR(progressive_radius2_scale(100000, a), r2, 1e-9 * r2);
  EXPECT_NEAR(progressive_radius2_scale(100000, a) * std::tgamma(1 + a) / std::pow(1e5, a - 1), 1.0,
              1e-4);
}

TEST(ProgressiveRadius, AlphaOneKeepsTheRadius) {
  for (uint64_t i : {1u, 2u, 10u, 1000000u}) EXPECT_EQ(progressive_radius2_scale(i, 1.0), 1.0);
}

TEST(ProgressiveRadius, AlphaIsValidated) {
  for (double bad : {0.0, -0.5, 1.0001, std::nan("")})
    EXPECT_THROW(validate_alpha(bad), std::invalid_argument) << bad;
  EXPECT_NO_THROW(validate_alpha(1.0));
  EXPECT_NO_THROW(validate_alpha(1e-6));
}

// SPPM's update: N' = N + alpha M, R'^2 = R^2 N' / (N + M), tau' = (tau + flux) R'^2 / R^2.
TEST(ProgressiveStats, UpdateByHand) {
  ProgressiveStats s;
  s.r2 = 4;
  const double flux1[3] = {3, 6, 9};
  progressive_update(s, 3, flux1, 0.5);  // N' = 1.5, ratio 0.5
  EXPECT_DOUBLE_EQ(s.n, 1.5);
  EXPECT_DOUBLE_EQ(s.r2, 2);
  EXPECT_DOUBLE_EQ(s.tau[0], 1.5);
  EXPECT_DOUBLE_EQ(s.tau[2], 4.5);
  const double flux2[3] = {0.5, 0, 0};
  progressive_update(s, 2, flux2, 0.5);  // N' = 2.5, ratio 2.5 / 3.5
  EXPECT_DOUBLE_EQ(s.n, 2.5);
  EXPECT_DOUBLE_EQ(s.r2, 2 * 2.5 / 3.5);
  EXPECT_DOUBLE_EQ(s.tau[0], 2.0 * 2.5 / 3.5);
  const double none[3] = {1, 1, 1};
  progressive_update(s, 0, none, 0.5);  // no photon: nothing changes
  EXPECT_DOUBLE_EQ(s.n, 2.5);
  // alpha = 1: the radius stays, tau accumulates.
  ProgressiveStats f;
  f.r2 = 1;
  progressive_update(f, 7, flux1, 1.0);
  EXPECT_DOUBLE_EQ(f.r2, 1);
  EXPECT_DOUBLE_EQ(f.tau[1], 6);
}

// ---------------------------------------------------------------------------------------
// Renders

using test::load;
using test::Loaded;

using test::film_mean;
using test::stat;

RenderOptions progressive_options(Method m, uint64_t photons, uint32_t passes, uint32_t spp,
                                  uint64_t seed) {
  RenderOptions o;
  o.method = m;
  o.spp = spp;
  o.seed = seed;
  o.passes = passes;
  o.pm.global_photons = photons;
  o.pm.caustic_photons = 0;  // the test scenes have no ideal specular surface
  o.pm.caustic_map = false;
  o.pm.gather_theta = 2;
  o.pm.gather_phi = 8;
  return o;
}

TEST(ProgressivePassSeed, FirstPassKeepsTheSeed) {
  EXPECT_EQ(progressive_pass_seed(7, 1), 7u);
  EXPECT_NE(progressive_pass_seed(7, 2), 7u);
  EXPECT_NE(progressive_pass_seed(7, 2), progressive_pass_seed(7, 3));
  EXPECT_NE(progressive_pass_seed(7, 2), progressive_pass_seed(8, 2));
}

// alpha = 1 keeps the radius: 8 passes are 8 independent one-pass estimates, so their mean has
// the one-pass estimator's expectation (its bias stays: 1000 photons and k = 100 blur the
// diffuse Cornell box a lot) and an eighth of its variance. 12 one-pass runs (seeds 101..112)
// against 12 eight-pass runs (seeds 1..12, independent of the first): Welch's t-test of equal
// means at p > 0.001, and the variance ratio must exceed 1 (if it is 8, as it should be,
// F(11, 11) < 1/8 has probability 6e-4). Able to fail: passes that reused the first pass's
// photons (one seed for every pass) keep the full variance and fail the second check.
TEST(ProgressivePm, AlphaOneAveragesToTheOnePassExpectation) {
  Loaded s = load("cornell-diffuse");
  std::vector<double> one, eight;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    RenderOptions a = progressive_options(Method::PmDirect, 1000, 1, 2, 100 + seed);
    a.pm.k = 100;
    one.push_back(film_mean(test::render_scene(*s.scene, s.cam, 8, 8, a).film));
    RenderOptions b = progressive_options(Method::PmDirect, 1000, 8, 2, seed);
    b.pm.k = 100;
    b.alpha = 1;
    RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8, b);
    EXPECT_EQ(stat(r, "pm.passes"), 8);
    EXPECT_EQ(stat(r, "pm.last_radius_scale"), 1);
    eight.push_back(film_mean(r.film));
  }
  const test::MeanVar x = test::mean_var(one), y = test::mean_var(eight);
  std::printf("one pass: %.5f +- %.5f (sd %.5f); 8 passes, alpha 1: %.5f +- %.5f (sd %.5f)\n",
              x.mean, x.standard_error(), std::sqrt(x.var), y.mean, y.standard_error(),
              std::sqrt(y.var));
  EXPECT_GT(test::welch_t_test(one, eight), 0.001);
  EXPECT_GT(x.var, y.var) << "the passes' mean did not reduce the variance";
}

// Furnace: every estimate must reach the exact 1/(1-a) as passes grow. Six seeds; the error
// of the mean over seeds plus its 99% t-interval half-width (4.03 standard errors, 5 dof)
// must lie below `bound` (relative), about twice the measured reach (docs/pm.md: sppm 1.18%
// and 1.41%, pm 0.65% and 1.49% at a = 0.5 and 0.95). Able to fail: counting the direct photons at
// sppm's visible points (next-event estimation has them) adds 1/(1/(1-a)) of the answer: +50% at a
// = 0.5.
void check_progressive_furnace(const std::string& name, double albedo, Method m, uint64_t photons,
                               uint32_t passes, uint32_t spp, double bound) {
  Loaded s = load(name);
  const double exact = 1.0 / (1.0 - albedo);
  std::vector<double> means;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    RenderOptions o = progressive_options(m, photons, passes, spp, seed);
    o.pm.irradiance_cache = false;
    RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8, o);
    means.push_back(film_mean(r.film));
  }
  const test::MeanVar mv = test::mean_var(means);
  const double reach = (std::fabs(mv.mean - exact) + 4.03 * mv.standard_error()) / exact;
  std::printf(
      "%s %s %u passes x %llu photons: mean %.4f (exact %.4f) +- %.4f, reach %.2f%% "
      "(bound %.2f%%)\n",
      name.c_str(), std::string(method_name(m)).c_str(), passes,
      static_cast<unsigned long long>(photons), mv.mean, exact, mv.standard_error(), 100 * reach,
      100 * bound);
  EXPECT_LT(reach, bound) << name << " " << method_name(m);
}

TEST(SppmFurnace, Half) {
  check_progressive_furnace("furnace-0.5", 0.5, Method::Sppm, 4000, 8, 2, 0.025);
}
TEST(SppmFurnace, NinetyFive) {
  check_progressive_furnace("furnace-0.95", 0.95, Method::Sppm, 20000, 8, 2, 0.03);
}
TEST(ProgressivePmFurnace, Half) {
  check_progressive_furnace("furnace-0.5", 0.5, Method::Pm, 2000, 6, 2, 0.015);
}
TEST(ProgressivePmFurnace, NinetyFive) {
  check_progressive_furnace("furnace-0.95", 0.95, Method::Pm, 10000, 6, 2, 0.03);
}

// Bit-identical images with 1 and 2 threads, for both progressive methods (the cache on, for
// pm: its records are rebuilt every pass).
TEST(Progressive, SameImageAtAnyThreadCount) {
  Loaded s = load("cornell-diffuse");
  for (Method m : {Method::Pm, Method::Sppm}) {
    RenderOptions o = progressive_options(m, 2000, 3, 2, 5);
    std::vector<Color> images[2];
    for (int t = 0; t < 2; ++t) {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, t + 1);
      RenderResult r = test::render_scene(*s.scene, s.cam, 12, 12, o);
      for (int y = 0; y < 12; ++y)
        for (int x = 0; x < 12; ++x) images[t].push_back(r.film.value(x, y));
    }
    for (size_t i = 0; i < images[0].size(); ++i)
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(images[0][i][c], images[1][i][c]) << method_name(m) << " pixel " << i;
  }
}

// sppm's memory: visible points and pixel statistics are allocated once, and each pass's
// photon map is freed before the next: 2 and 12 passes use the same bytes (up to the few
// photons by which passes' stored counts differ: a pass stops after the path that reaches
// its target). Able to fail: keeping every pass's photons grows it 6x.
TEST(Sppm, MemoryIsFlatAcrossPasses) {
  Loaded s = load("cornell-diffuse");
  double bytes[2];
  int i = 0;
  for (uint32_t passes : {2u, 12u}) {
    RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8,
                                        progressive_options(Method::Sppm, 2000, passes, 1, 3));
    EXPECT_EQ(stat(r, "sppm.passes"), passes);
    bytes[i++] = stat(r, "sppm.bytes");
  }
  EXPECT_GT(bytes[0], 0);
  EXPECT_LT(bytes[1], 1.05 * bytes[0])
      << bytes[0] << " bytes after 2 passes, " << bytes[1] << " after 12";
}

// sppm's radii shrink with the passes (N grows by alpha M per pass) and stay fixed at
// alpha = 1.
TEST(Sppm, RadiusShrinksUnlessAlphaIsOne) {
  Loaded s = load("cornell-diffuse");
  RenderOptions o = progressive_options(Method::Sppm, 2000, 4, 1, 3);
  RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_LT(stat(r, "sppm.mean_radius"), 0.9 * stat(r, "sppm.first_radius"));
  o.alpha = 1;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_DOUBLE_EQ(stat(r, "sppm.mean_radius"), stat(r, "sppm.first_radius"));
}

// sppm's first radius (docs/pm.md, "The first radius"): min(bound, max(half a pixel width at
// the visible point, the 20th-nearest photon's distance)). At 4x4 pixels of cornell-diffuse a
// pixel spans about a quarter of the box, so the footprint term wins (and the bound clamps it)
// nearly everywhere; at 64x64 with 40k photons the k-nearest term wins somewhere. A bound of
// 1 mm clamps every pixel to it. Able to fail: the old rule (the bound everywhere) gives
// footprint share 0 and first radius = bound in the 64x64 case.
TEST(Sppm, FirstRadiusFromFootprintAndPhotons) {
  Loaded s = load("cornell-diffuse");
  RenderOptions o = progressive_options(Method::Sppm, 4000, 1, 1, 3);
  RenderResult r = test::render_scene(*s.scene, s.cam, 4, 4, o);
  EXPECT_GT(stat(r, "sppm.footprint_pixels"), 0.9);
  EXPECT_LE(stat(r, "sppm.first_radius"), stat(r, "sppm.radius_bound") * (1 + 1e-6));
  o.pm.global_photons = 40000;
  r = test::render_scene(*s.scene, s.cam, 64, 64, o);
  EXPECT_LT(stat(r, "sppm.footprint_pixels"), 0.9);
  EXPECT_LT(stat(r, "sppm.first_radius"), 0.8 * stat(r, "sppm.radius_bound"));
  o.pm.max_radius = 1e-3f;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_NEAR(stat(r, "sppm.first_radius"), 1e-3, 1e-9);
}

// Passes without --passes: sppm runs kSppmDefaultPasses, pm one; under a time budget
// --passes caps them (pm: 1 = one-pass pm, which then renders eye samples for the rest of
// the budget). Able to fail: a cap ignored under --time runs more passes in 1.5 s.
TEST(Progressive, DefaultPassesAndTheCapUnderTime) {
  Loaded s = load("cornell-diffuse");
  RenderOptions o = progressive_options(Method::Sppm, 1000, 0, 1, 3);
  RenderResult r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_EQ(stat(r, "sppm.passes"), 8);
  o.method = Method::Pm;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_EQ(stat(r, "pm.passes"), 1);
  o.time_budget = 1.5;
  o.passes = 1;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_EQ(stat(r, "pm.passes"), 1);
  EXPECT_GT(r.samples_per_pixel, 1u) << "one-pass pm under --time renders more eye samples";
  o.passes = 2;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_EQ(stat(r, "pm.passes"), 2);
  EXPECT_GT(r.samples_per_pixel, 2u);
  o.method = Method::Sppm;
  r = test::render_scene(*s.scene, s.cam, 8, 8, o);
  EXPECT_EQ(stat(r, "sppm.passes"), 2);
}

// Under a time budget with the pass sizes left to it (caustic render without --photons,
// --caustic-photons, --spp), progressive pm runs passes of kTimedPassDivisor times fewer
// photons and kTimedPassSpp samples per pixel (passes/pass_size.h), and records them; the
// sizes the caller gave stay as given. Able to fail: passes of the default 200k + 100k
// photons and 16 spp, or unrecorded sizes. Not a timing bound: one 20k + 10k pass at 16x16
// takes about 0.1 s on the shared machine, so 3 s leave room for many (the test asks for 2).
TEST(Progressive, TimeBudgetSizesThePasses) {
  Loaded s = load("cornell-box");
  RenderOptions o;
  o.method = Method::Pm;
  o.seed = 5;
  o.time_budget = 3;
  o.budget_sized = {true, true, true};
  RenderResult r = test::render_scene(*s.scene, s.cam, 16, 16, o);
  EXPECT_GE(stat(r, "pm.passes"), 2);
  EXPECT_EQ(stat(r, "pm.pass_global_photons"), 200000.0 / kTimedPassDivisor);
  EXPECT_EQ(stat(r, "pm.pass_caustic_photons"), 100000.0 / kTimedPassDivisor);
  EXPECT_EQ(stat(r, "pm.pass_spp"), kTimedPassSpp);
  EXPECT_EQ(stat(r, "pm.global.stored"), 200000.0 / kTimedPassDivisor);
  EXPECT_GE(r.samples_per_pixel, stat(r, "pm.passes") * kTimedPassSpp);
  EXPECT_EQ(r.stats.text("pm.pass_size"), "chosen for the time budget (docs/pm.md)");
  // Given counts are honoured; here only the global one.
  o.pm.global_photons = 3000;
  o.budget_sized.global_photons = false;
  o.time_budget = 1;
  r = test::render_scene(*s.scene, s.cam, 16, 16, o);
  EXPECT_EQ(stat(r, "pm.pass_global_photons"), 3000);
  EXPECT_EQ(stat(r, "pm.global.stored"), 3000);
  EXPECT_EQ(stat(r, "pm.pass_caustic_photons"), 100000.0 / kTimedPassDivisor);
  // Nothing left to the budget: every size as set.
  o.budget_sized = {};
  o.pm.caustic_photons = 2000;
  o.spp = 2;
  r = test::render_scene(*s.scene, s.cam, 16, 16, o);
  EXPECT_EQ(stat(r, "pm.pass_caustic_photons"), 2000);
  EXPECT_EQ(stat(r, "pm.pass_spp"), 2);
  EXPECT_EQ(r.stats.text("pm.pass_size"), "as given");
  // Without a budget the passes are as set even when left to it.
  o.time_budget = 0;
  o.passes = 2;
  o.budget_sized = {true, true, true};
  r = test::render_scene(*s.scene, s.cam, 16, 16, o);
  EXPECT_EQ(stat(r, "pm.pass_global_photons"), 3000);
  EXPECT_EQ(stat(r, "pm.pass_spp"), 2);
  EXPECT_EQ(r.samples_per_pixel, 4u);
}

}  // namespace
}  // namespace caustic
