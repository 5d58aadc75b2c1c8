// The unbiased reference tracers against exact answers and against each other:
// - furnace scenes: `path` and `light` agree with 1/(1-a) (one-sample t-tests over seeds);
// - diffuse Cornell box: `path` and `light` agree per block (Welch t-tests, Sidak-corrected);
// - diffuse Cornell box and the default scene against Mitsuba 3 (tests/data/refs): block
//   means by a chi-square over blocks and a largest-|z| test, with our pixels' variance and the
//   reference's own noise in the errors and the channels' correlation in the chi-square;
//   calibrated over 20 seeds (docs/testing.md);
// - Russian roulette through glass judged by beta x eta_scale.
// Each test states its significance and fails for a factor-of-two (or far smaller) error.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/sampler.h"
#include "passes/estimators.h"
#include "passes/shading.h"
#include "render_util.h"
#include "scenes/loader.h"
#include "stats.h"

namespace caustic {
namespace {

using test::render_scene;

constexpr double kAlpha = 0.01;

std::vector<double> furnace_means(const Scene& scene, const Camera& cam, Method method,
                                  uint32_t spp, int repeats) {
  std::vector<double> means;
  for (int r = 0; r < repeats; ++r) {
    RenderOptions opt;
    opt.method = method;
    opt.spp = spp;
    opt.seed = 1000 + r;
    RenderResult res = render_scene(scene, cam, 16, 16, opt);
    double m = 0;
    for (int c = 0; c < 3; ++c) m += test::image_mean(res.film, c) / 3;
    means.push_back(m);
  }
  return means;
}

void check_furnace(const std::string& name, double albedo, Method method, uint32_t spp) {
  SceneData data = load_gltf(test::scene_path(name));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  const double exact = 1.0 / (1.0 - albedo);
  std::vector<double> means = furnace_means(scene, cam, method, spp, 10);
  test::MeanVar mv = test::mean_var(means);
  double p = test::t_test_one_sample(means, exact);
  EXPECT_GT(p, kAlpha) << name << " " << method_name(method) << ": mean " << mv.mean << " +- "
                       << mv.standard_error() << ", exact " << exact;
  // Power: the test resolves a 2% error (so a factor of two cannot pass).
  EXPECT_LT(mv.standard_error() / exact, 0.005) << "too noisy to be a test";
}

TEST(Furnace, PathHalf) { check_furnace("furnace-0.5", 0.5, Method::Path, 16); }
TEST(Furnace, PathNinetyFive) { check_furnace("furnace-0.95", 0.95, Method::Path, 32); }
TEST(Furnace, LightHalf) { check_furnace("furnace-0.5", 0.5, Method::Light, 128); }
TEST(Furnace, LightNinetyFive) { check_furnace("furnace-0.95", 0.95, Method::Light, 32); }

// A lossless glass sphere inside the furnace leaves the radiance uniform: the pixels that see
// it (the central block) must be exactly 1/(1-a) too. Losing internal reflection inside the
// glass, or mis-scaling radiance at refraction, darkens or brightens them.
TEST(Furnace, PathSeesThroughGlassExactly) {
  SceneData data = load_gltf(test::scene_path("furnace-glass"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  std::vector<double> centre, whole;
  for (int r = 0; r < 10; ++r) {
    RenderOptions opt;
    opt.method = Method::Path;
    opt.spp = 64;
    opt.seed = 300 + r;
    RenderResult res = render_scene(scene, cam, 24, 24, opt);
    double c = 0, w = 0;
    for (int ch = 0; ch < 3; ++ch) {
      c += test::block_mean(res.film, 8, 8, 8, 8, ch) / 3;  // inside the sphere's silhouette
      w += test::image_mean(res.film, ch) / 3;
    }
    centre.push_back(c);
    whole.push_back(w);
  }
  const double alpha = test::sidak(kAlpha, 2);
  test::MeanVar mc = test::mean_var(centre);
  EXPECT_GT(test::t_test_one_sample(centre, 2.0), alpha)
      << "through glass: " << mc.mean << " +- " << mc.standard_error();
  EXPECT_GT(test::t_test_one_sample(whole, 2.0), alpha)
      << "whole image: " << test::mean_var(whole).mean;
  EXPECT_LT(mc.standard_error() / 2.0, 0.005) << "too noisy to be a test";
}

TEST(CornellDiffuse, PathAndLightAgreePerBlock) {
  SceneData data = load_gltf(test::scene_path("cornell-diffuse"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  constexpr int kW = 32, kH = 32, kB = 8, kRepeats = 6;
  auto blocks = [&](Method m, uint32_t spp, uint64_t seed0) {
    std::vector<std::vector<double>> v((kW / kB) * (kH / kB) * 3);
    for (int r = 0; r < kRepeats; ++r) {
      RenderOptions opt;
      opt.method = m;
      opt.spp = spp;
      opt.seed = seed0 + r;
      RenderResult res = render_scene(scene, cam, kW, kH, opt);
      size_t k = 0;
      for (int by = 0; by < kH; by += kB)
        for (int bx = 0; bx < kW; bx += kB)
          for (int c = 0; c < 3; ++c)
            v[k++].push_back(test::block_mean(res.film, bx, by, kB, kB, c));
    }
    return v;
  };
  auto path = blocks(Method::Path, 64, 10);
  auto light = blocks(Method::Light, 256, 20);
  const double alpha = test::sidak(kAlpha, static_cast<int>(path.size()));
  int tested = 0;
  for (size_t k = 0; k < path.size(); ++k) {
    test::MeanVar a = test::mean_var(path[k]), b = test::mean_var(light[k]);
    if (a.mean == 0 && b.mean == 0) continue;
    ++tested;
    EXPECT_GT(test::welch_t_test(path[k], light[k]), alpha)
        << "block " << k / 3 << " channel " << k % 3 << ": path " << a.mean << " +- "
        << a.standard_error() << ", light " << b.mean << " +- " << b.standard_error();
    // Power: each block's comparison resolves a 10% difference.
    EXPECT_LT(std::hypot(a.standard_error(), b.standard_error()),
              0.1 * std::max(a.mean, b.mean) / 3.5)
        << "block " << k / 3 << " too noisy to test";
  }
  EXPECT_GT(tested, 40);
}

/// `path` rendered as `parts` independent sub-renders of spp / parts samples each
/// (independent sampler, seeds seed x 1000 + k), pooled per pixel: the mean, the variance of
/// the mean per channel (from the films' own variance estimates: exactly what one film of all
/// the samples would hold) and the covariance of the mean between channels as the sub-renders'
/// pixel means estimate it (the film keeps no cross-channel products). The independent sampler,
/// as the references used: with QMC the per-pixel variance estimate would overstate the error.
struct PooledRender {
  int width = 0, height = 0;
  uint32_t spp = 0;
  std::vector<std::array<double, 3>> mean, var;  // var: of the mean, per channel
  std::vector<std::array<double, 6>> sub_cov;    // of the mean, RR GG BB RG RB GB
};

constexpr int kPair[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};

PooledRender render_pooled(const SceneData& data, int width, int height, uint32_t spp,
                           uint64_t seed, int parts) {
  Camera cam = data.cameras.front();
  Scene scene{SceneData(data)};
  const size_t n = static_cast<size_t>(width) * height;
  const double m = static_cast<double>(spp / parts), total = m * parts;
  std::vector<std::array<double, 3>> sum(n), sum2(n);
  std::vector<std::array<double, 6>> products(n);  // sums over sub-renders of mean products
  for (int k = 0; k < parts; ++k) {
    RenderOptions opt;
    opt.method = Method::Path;
    opt.spp = spp / parts;
    opt.seed = seed * 1000 + k;
    opt.sampler = SamplerKind::Independent;
    RenderResult res = test::render_scene(scene, cam, width, height, opt);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const size_t i = static_cast<size_t>(y) * width + x;
        const Color v = res.film.value(x, y), var = res.film.variance_of_mean(x, y);
        for (int c = 0; c < 3; ++c) {
          sum[i][c] += m * v[c];
          // The sub-render's sum of squares, from its sample variance (var x m) and mean.
          sum2[i][c] += (m - 1) * m * var[c] + m * double(v[c]) * v[c];
        }
        for (int j = 0; j < 6; ++j) products[i][j] += double(v[kPair[j][0]]) * v[kPair[j][1]];
      }
  }
  PooledRender r;
  r.width = width, r.height = height, r.spp = static_cast<uint32_t>(total);
  r.mean.resize(n);
  r.var.resize(n);
  r.sub_cov.resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      r.mean[i][c] = sum[i][c] / total;
      const double var = (sum2[i][c] - total * r.mean[i][c] * r.mean[i][c]) / (total - 1);
      r.var[i][c] = std::max(var, 0.0) / total;
    }
    // The sub-means' sample covariance over `parts` estimates the mean's covariance.
    for (int j = 0; j < 6; ++j)
      r.sub_cov[i][j] = (products[i][j] - parts * r.mean[i][kPair[j][0]] * r.mean[i][kPair[j][1]]) /
                        (parts - 1) / parts;
  }
  return r;
}

/// How a render compares with a reference image in blocks of b x b pixels. Per block and
/// channel the z-score of the difference of the block means: over the standard error from
/// our pixels' variance of the mean, summed, plus the reference's. The reference's noise is one
/// figure, its RMSE against the exact image over all pixels and channels (`noise`); it is spread
/// over pixels and channels in proportion to our per-sample variance (Mitsuba's `path` and ours
/// are the same kind of estimator, so their noise has the same shape; `ref_scale` is the factor
/// that matches the figure, 1 when the two renderers are equally noisy per sample). A flat
/// figure instead would overstate the noise of dark channels tenfold: blue on the red and green
/// walls, whose z-scores then all but vanish (blue's chi-square was 150-176 over 256 blocks on
/// every seed, p = 1).
///
/// The block's statistic is s = z_R^2 + z_G^2 + z_B^2. The channels' errors are correlated (the
/// same paths carry all three), so s is not chi-square with 3 degrees of freedom but a sum of
/// the correlation matrix's eigenvalues times chi-square(1) variables: mean tr(R), variance
/// 2 tr(R^2). It is matched to g x chi-square(h) with g = tr(R^2) / tr(R), h = tr(R)^2 / tr(R^2)
/// (Satterthwaite; exact for uncorrelated channels, g = 1, h = 3, and for identical ones, g = 3,
/// h = 1), and so is the sum over blocks (means and variances add). R comes from the
/// sub-renders' pixel means, pooled over the block. (The Mahalanobis distance would use R's
/// inverse: where the channels are nearly proportional it amplifies the tiny colour-ratio noise
/// of R's estimate and any 0.1% difference in how two renderers turn colours into RGB.)
/// Two tests: the sum over blocks (its p-value from the matched chi-square), for errors spread
/// over the image, and the largest |z| of any block and channel, for an error in one block
/// (Sidak over all blocks and channels: by Sidak's inequality conservative for correlated
/// normal z-scores, so the correlation between channels cannot make it fail more often than
/// alpha; the matched chi-square, exact in its first two moments, underestimates the far tail
/// that a largest-of-256 test reads). `p` is the smaller p-value, Sidak-corrected for the two.
struct BlockComparison {
  double sum = 0, sum_p = 1, sum_dof = 0;  // sum over blocks, its p-value and h
  int blocks = 0;
  double max_z = 0, max_p = 1;  // largest |z|, its p-value over all blocks and channels
  int max_block = -1;
  double p = 1;
  double ref_scale = 0;
  double mean_rel_se = 0;  // a block's standard error over its mean, averaged: the resolution
  std::array<double, 3> channel_sum{};  // per channel sum of z^2 over blocks (diagnostics)
};

BlockComparison compare_blocks(const PooledRender& ours, const Image& ref, double noise,
                               double ref_spp, int b) {
  BlockComparison r;
  const size_t n_pix = ours.var.size();
  // The reference's per-pixel variance: ours per sample (x spp) times ref_factor, chosen so
  // that its mean over pixels and channels is noise^2.
  double per_sample = 0;
  for (size_t i = 0; i < n_pix; ++i)
    for (int c = 0; c < 3; ++c) per_sample += ours.var[i][c] * ours.spp;
  per_sample /= 3.0 * n_pix;
  const double ref_factor = per_sample > 0 ? noise * noise / per_sample : 0;
  r.ref_scale = ref_factor * ref_spp;
  double rel = 0, mean_total = 0, var_total = 0;
  int rel_n = 0;
  int tests = 0;
  for (int by = 0; by + b <= ref.height; by += b)
    for (int bx = 0; bx + b <= ref.width; bx += b) {
      double diff[3] = {0, 0, 0}, var[3] = {0, 0, 0}, theirs[3] = {0, 0, 0};
      double sub[6] = {0, 0, 0, 0, 0, 0};
      for (int y = by; y < by + b; ++y)
        for (int x = bx; x < bx + b; ++x) {
          const size_t i = static_cast<size_t>(y) * ours.width + x;
          for (int c = 0; c < 3; ++c) {
            diff[c] += ours.mean[i][c] - ref.at(x, y, c);
            var[c] += ours.var[i][c];
            theirs[c] += ref.at(x, y, c);
          }
          for (int j = 0; j < 6; ++j) sub[j] += ours.sub_cov[i][j];
        }
      const double n = static_cast<double>(b) * b;
      double s = 0, tr = 0, tr2 = 0;  // the block's statistic, tr(R), tr(R^2)
      bool has[3] = {false, false, false};
      for (int c = 0; c < 3; ++c) {
        const double v = var[c] * (1 + ref_factor * ours.spp) / (n * n), d = diff[c] / n;
        if (v == 0) {
          // Exactly 0 in ours with no variance: the reference must be 0 there too.
          EXPECT_EQ(d, 0) << "block at " << bx << "," << by << " channel " << c
                          << ": no noise to explain the difference";
          continue;
        }
        has[c] = true;
        const double z2 = d * d / v;
        s += z2;
        ++tests;
        if (std::sqrt(z2) > r.max_z) r.max_z = std::sqrt(z2), r.max_block = r.blocks;
        r.channel_sum[c] += z2;
        tr += 1, tr2 += 1;
        if (theirs[c] > 0) rel += std::sqrt(v) / (theirs[c] / n), ++rel_n;
      }
      for (int j = 3; j < 6; ++j) {
        const int p = kPair[j][0], q = kPair[j][1];
        const double d = std::sqrt(sub[p] * sub[q]);
        if (!has[p] || !has[q] || !(d > 0)) continue;
        const double rho = std::clamp(sub[j] / d, -1.0, 1.0);
        tr2 += 2 * rho * rho;  // tr(R^2) = sum of all squared entries
      }
      ++r.blocks;
      if (tr == 0) continue;
      r.sum += s;
      mean_total += tr;
      var_total += 2 * tr2;
    }
  if (mean_total > 0) {
    const double g = var_total / (2 * mean_total);
    r.sum_dof = 2 * mean_total * mean_total / var_total;
    r.sum_p = test::chi2_survival(r.sum / g, r.sum_dof);
  }
  r.max_p = 1 - std::pow(1 - test::z_two_sided_p(r.max_z), static_cast<double>(tests));
  r.p = 1 - std::pow(1 - std::min(r.sum_p, r.max_p), 2.0);
  r.mean_rel_se = rel_n ? rel / rel_n : 0;
  return r;
}

/// A reference: the image, its noise figure and its samples per pixel.
struct Reference {
  Image image;
  double noise = 0, spp = 0;
};

BlockComparison path_against(const SceneData& data, const Reference& ref, uint32_t spp,
                             uint64_t seed, int b, int parts = 4) {
  return compare_blocks(render_pooled(data, ref.image.width, ref.image.height, spp, seed, parts),
                        ref.image, ref.noise, ref.spp, b);
}

/// The comparison accepts at kAlpha; `resolution`: a block's standard error is below that
/// fraction of its mean, on average (power).
void expect_agreement(const BlockComparison& r, double resolution) {
  EXPECT_GT(r.p, kAlpha) << "sum of block statistics " << r.sum << " (p = " << r.sum_p
                         << "), largest |z| " << r.max_z << " in block " << r.max_block
                         << " (p = " << r.max_p << " over " << r.blocks
                         << " blocks); per channel sum of z^2: " << r.channel_sum[0] << ", "
                         << r.channel_sum[1] << ", " << r.channel_sum[2];
  EXPECT_LT(r.mean_rel_se, resolution) << "too noisy to be a test";
}

/// The cornell-diffuse reference (refs/README.md: 256x256, 7680 spp, own RMSE 0.0030).
Reference cornell_diffuse_reference() {
  const std::string dir = std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/cornell-diffuse/";
  Reference r{read_image(dir + "cornell-diffuse.exr"), 0.0030, 7680};
  EXPECT_GE(r.image.channels.size(), 3u);
  return r;
}

/// The default scene's reference (tests/data/refs/cornell-box-64.json: 64x64, 65536 spp, made
/// by bench/mitsuba_reference.py), with its noise figure and spp from the JSON.
Reference cornell_box_reference() {
  const std::string dir = std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/";
  std::ifstream meta_file(dir + "cornell-box-64.json");
  EXPECT_TRUE(meta_file) << "missing " << dir << "cornell-box-64.json";
  const nlohmann::json meta = nlohmann::json::parse(meta_file);
  Reference r{read_image(dir + "cornell-box-64.exr"), meta["noise_rmse"].get<double>(),
              meta["spp"].get<double>()};
  EXPECT_GE(r.image.channels.size(), 3u);
  return r;
}

SceneData cornell_diffuse_scene() {
  return load_gltf(std::string(CAUSTIC_SOURCE_DIR) +
                   "/tests/data/refs/cornell-diffuse/cornell-diffuse.gltf");
}

// The shared reference's image carries no variance layer, only its noise figure (see
// compare_blocks). 256x256 at 32 spp (4 sub-renders of 8) in blocks of 16x16: 256 blocks, a
// block's standard error 1.8% of its mean. Seed 1 is not a chosen seed: over seeds 1-20 the
// p-values are uniform (docs/testing.md; MitsubaCalibration below), and a 1% error in the MIS
// weight gives p = 0.
TEST(CornellDiffuse, PathMatchesMitsubaReference) {
  const BlockComparison r =
      path_against(cornell_diffuse_scene(), cornell_diffuse_reference(), 32, 1, 16);
  std::printf("cornell-diffuse: p %.4f (sum %.4f, largest %.4f), reference noise scale %.3f\n", r.p,
              r.sum_p, r.max_p, r.ref_scale);
  expect_agreement(r, 0.025);
}

// The default scene, glass and mirror spheres included, against a Mitsuba render of it:
// ideal reflection, refraction with Fresnel and total internal reflection, and the caustic
// under the glass sphere, as an independent renderer computes them. The same comparison
// rejects the scene with the mirror's reflectance lowered from 0.9 to 0.85: it can fail.
// 1024 spp (4 sub-renders of 256) in blocks of 16x16. The light that reaches the ceiling and
// floor through the spheres (L S+ D, found only when a BSDF sample hits the light through them)
// makes the block means skewed, but at this sample count the test is calibrated: over seeds
// 1-20 none fell below alpha and the p-values are uniform (docs/testing.md).
TEST(CornellBox, PathMatchesMitsubaReference) {
  const Reference ref = cornell_box_reference();
  SceneData data = load_gltf(test::scene_path("cornell-box"));
  const BlockComparison r = path_against(data, ref, 1024, 1, 16);
  std::printf("cornell-box: p %.4f (sum %.4f, largest %.4f), reference noise scale %.3f\n", r.p,
              r.sum_p, r.max_p, r.ref_scale);
  expect_agreement(r, 0.01);
  bool found = false;
  for (Material& m : data.materials)
    if (m.kind == MaterialKind::Mirror) m.base_color = Color(0.85f), found = true;
  ASSERT_TRUE(found);
  EXPECT_LT(path_against(data, ref, 1024, 1, 16).p, kAlpha)
      << "a mirror 5% too dark went unnoticed";
}

// Calibration of the two comparisons above (about 20 x their time, so not part of the suite:
// run with --gtest_also_run_disabled_tests --gtest_filter='MitsubaCalibration.*'): over seeds
// 1..20 it prints every p-value and expects them uniform, as calibrated p-values are
// (Kolmogorov-Smirnov, alpha 0.01) with at most 2 of the 20 below kAlpha (binomial: P(X >= 3)
// = 0.001 at the stated alpha). docs/testing.md has the measured table.
double ks_uniform_p(std::vector<double> p) {
  std::sort(p.begin(), p.end());
  const double n = static_cast<double>(p.size());
  double d = 0;
  for (size_t i = 0; i < p.size(); ++i) d = std::max({d, (i + 1) / n - p[i], p[i] - i / n});
  // Asymptotic Kolmogorov distribution with Stephens' small-sample correction.
  const double t = (std::sqrt(n) + 0.12 + 0.11 / std::sqrt(n)) * d;
  double q = 0;
  for (int j = 1; j < 100; ++j) q += 2 * (j % 2 ? 1 : -1) * std::exp(-2.0 * j * j * t * t);
  return std::clamp(q, 0.0, 1.0);
}

void calibrate(const char* what, const SceneData& data, const Reference& ref, uint32_t spp, int b) {
  std::vector<double> ps;
  int fails = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const BlockComparison r = path_against(data, ref, spp, seed, b);
    std::printf(
        "%s seed %2llu: p %.4f (sum %.1f, %.1f dof: p %.4f; largest |z|: block %d, %.2f: p %.4f); "
        "per channel sum of z^2 %.1f, %.1f, %.1f over %d blocks\n",
        what, static_cast<unsigned long long>(seed), r.p, r.sum, r.sum_dof, r.sum_p, r.max_block,
        r.max_z, r.max_p, r.channel_sum[0], r.channel_sum[1], r.channel_sum[2], r.blocks);
    std::fflush(stdout);
    ps.push_back(r.p);
    fails += r.p <= kAlpha;
  }
  const double ks = ks_uniform_p(ps);
  std::printf("%s: %d of 20 below %.2f; Kolmogorov-Smirnov p %.3f\n", what, fails, kAlpha, ks);
  EXPECT_LE(fails, 2) << what;
  EXPECT_GT(ks, 0.01) << what;
}

TEST(MitsubaCalibration, DISABLED_TwentySeeds) {
  calibrate("cornell-diffuse", cornell_diffuse_scene(), cornell_diffuse_reference(), 32, 16);
  calibrate("cornell-box", load_gltf(test::scene_path("cornell-box")), cornell_box_reference(),
            1024, 16);
}

TEST(Determinism, SameSeedSameImageAcrossThreadCounts) {
  SceneData data = load_gltf(test::scene_path("cornell-box"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  for (Method m : {Method::Path, Method::Light}) {
    RenderOptions opt;
    opt.method = m;
    opt.spp = 2;
    opt.seed = 5;
    std::vector<Color> one, two;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      RenderResult r = render_scene(scene, cam, 24, 24, opt);
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 24; ++x) one.push_back(r.film.value(x, y));
    }
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      RenderResult r = render_scene(scene, cam, 24, 24, opt);
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 24; ++x) two.push_back(r.film.value(x, y));
    }
    ASSERT_EQ(one.size(), two.size());
    for (size_t i = 0; i < one.size(); ++i)
      ASSERT_TRUE(one[i] == two[i]) << method_name(m) << " pixel " << i;
    opt.seed = 6;
    RenderResult other = render_scene(scene, cam, 24, 24, opt);
    bool differs = false;
    for (int i = 0; i < 24 * 24 && !differs; ++i)
      differs = !(other.film.value(i % 24, i / 24) == one[i]);
    EXPECT_TRUE(differs) << "a different seed must give a different image";
  }
}

TEST(PathPackets, EachPathOfAPacketIsWhatItWouldBeAlone) {
  // path_li advances up to 16 paths in lockstep and traces their rays as packets; a path of a
  // packet must come out as it does alone (a packet of one goes through the single-ray
  // calls). Only Embree's packet kernels may round the last bits of t and the barycentrics
  // differently, which can move a rare path onto another branch: per sample the two values
  // must agree to 1e-4 relative for at least 99% of the samples, and the mean over all to
  // 1e-3. Mixing samples up (a light sample added to another path, a lost throughput update)
  // breaks both by far. Cornell box with glass and mirror: delta and MIS vertices.
  SceneData data = load_gltf(test::scene_path("cornell-box"));
  Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera camera(cam, 32, 32);
  RenderOptions opt;
  opt.method = Method::Path;
  EstimatorContext ctx{scene, opt, nullptr};
  auto sampler = make_sampler(SamplerKind::Sobol, 7, 8);
  RayCounts rays_packed, rays_alone;
  int agree = 0, total = 0;
  double sum_packed = 0, sum_alone = 0;
  for (uint32_t y = 0; y < 32; ++y)
    for (uint32_t x = 0; x < 32; ++x) {
      std::array<CameraSample, Scene::kPacketSize> packet;
      for (uint32_t i = 0; i < Scene::kPacketSize; ++i) {
        sampler->start(x, y, i);
        sampler->seek(dims::kPixel);
        Vec2 j = sampler->next_2d();
        packet[i].id = {x, y, i};
        packet[i].ray = camera.generate({x + j.x, y + j.y});
        packet[i].hit = scene.intersect(packet[i].ray);
      }
      std::array<CameraSample, Scene::kPacketSize> alone = packet;
      // The sampler is left at unrelated samples: path_li must start each path's own.
      sampler->start(31 - x, y, 1000);
      path_li(ctx, packet, *sampler, rays_packed);
      for (CameraSample& c : alone) {
        sampler->start(x, 31 - y, 2000 + c.id.index);
        path_li(ctx, std::span(&c, 1), *sampler, rays_alone);
      }
      for (size_t i = 0; i < Scene::kPacketSize; ++i) {
        const double a = average(packet[i].radiance), b = average(alone[i].radiance);
        sum_packed += a;
        sum_alone += b;
        ++total;
        if (std::fabs(a - b) <= 1e-4 * std::max(std::fabs(b), 1e-3)) ++agree;
      }
    }
  EXPECT_GE(agree, 0.99 * total) << agree << " of " << total << " samples agree";
  EXPECT_NEAR(sum_packed / total, sum_alone / total, 1e-3 * sum_alone / total);
  EXPECT_GT(sum_alone, 0);
  EXPECT_GT(rays_packed.shadow + rays_packed.bounce, 0u);
  EXPECT_NEAR(static_cast<double>(rays_packed.bounce), static_cast<double>(rays_alone.bounce),
              0.01 * static_cast<double>(rays_alone.bounce));
}

// Russian roulette inside glass: a refraction into glass (eta 1.5) weights radiance by
// 1 / 2.25, which leaving gives back. The roulette judges the path by beta x eta_scale, so the
// entering path survives with probability 1 (not 0.44) and leaves with beta and eta_scale
// back at 1.
TEST(RussianRoulette, RefractionDoesNotLowerSurvival) {
  Material m;
  m.kind = MaterialKind::Dielectric;
  m.base_color = Color(1.0f);
  m.ior = 1.5f;
  Shading sh{Frame(Vec3(0, 0, 1)), Vec3(0, 0, 1), Bsdf::from_material(m)};
  const Vec3 wo = normalize(Vec3(0.3f, 0.1f, 1.0f));  // outside, above the surface
  const float u_lobe = 0.999f;                        // past the Fresnel reflectance: refract
  const auto in =
      sh.bsdf.sample(sh.frame.to_local(wo), u_lobe, Vec2(0.5f, 0.5f), Transport::Radiance);
  ASSERT_TRUE(in && in->transmission);
  EXPECT_FLOAT_EQ(in->eta, 1.5f);
  const float weight = in->weight.x;  // (1 - F) / (1 - F) / 2.25
  EXPECT_NEAR(weight, 1 / 2.25f, 1e-6f);
  // u = 0.9: kept at survival 1 with its weight unchanged; a roulette on beta alone (0.44)
  // would have ended the path.
  const auto kept = continue_path(sh, wo, in, 0.9f, 5, 3, Color(1.0f), 1.0f);
  ASSERT_TRUE(kept.has_value());
  EXPECT_FLOAT_EQ(kept->eta_scale, 2.25f);
  EXPECT_FLOAT_EQ(kept->beta.x, weight);
  EXPECT_TRUE(continue_path(sh, wo, in, 0.9999f, 5, 3, Color(1.0f), 1.0f).has_value());
  // A path worth 0.5 (beta 0.5 x eta_scale 2.25 x 1 / 2.25) survives with 0.5, and its weight
  // doubles; above 0.5 it ends.
  const auto half = continue_path(sh, wo, in, 0.4f, 5, 3, Color(0.5f), 1.0f);
  ASSERT_TRUE(half.has_value());
  EXPECT_FLOAT_EQ(half->beta.x, weight);
  EXPECT_FALSE(continue_path(sh, wo, in, 0.6f, 5, 3, Color(0.5f), 1.0f).has_value());
  // Leaving: from inside (the frame's other side), eta 1 / 1.5.
  const Vec3 wo_in = normalize(Vec3(0.1f, 0.05f, -1.0f));
  const auto out =
      sh.bsdf.sample(sh.frame.to_local(wo_in), u_lobe, Vec2(0.5f, 0.5f), Transport::Radiance);
  ASSERT_TRUE(out && out->transmission);
  const auto left = continue_path(sh, wo_in, out, 0.5f, 5, 3, kept->beta, kept->eta_scale);
  ASSERT_TRUE(left.has_value());
  EXPECT_NEAR(left->eta_scale, 1.0f, 1e-6f);
  // A reflection keeps eta_scale.
  const auto refl =
      sh.bsdf.sample(sh.frame.to_local(wo), 0.0f, Vec2(0.5f, 0.5f), Transport::Radiance);
  ASSERT_TRUE(refl && !refl->transmission);
  const auto reflected = continue_path(sh, wo, refl, 0.5f, 5, 3, Color(1.0f), 2.25f);
  ASSERT_TRUE(reflected.has_value());
  EXPECT_EQ(reflected->eta_scale, 2.25f);
  // Fractional termination reads beta x eta_scale too: 0.006 / 2.25 = 0.0027 is below the
  // threshold 0.005, but the path's 0.006 is not.
  EXPECT_TRUE(
      continue_path(sh, wo, in, 0.5f, 5, 3, Color(0.006f), 1.0f, Termination::Fractional, 0.005f));
  EXPECT_FALSE(
      continue_path(sh, wo, in, 0.5f, 5, 3, Color(0.004f), 1.0f, Termination::Fractional, 0.005f));
}

TEST(PathLanes, FourLaneCodeIsTheOnePathCode) {
  // path_li shades, light-samples and continues Lambertian vertices four paths at a time and
  // traces in packets. With its packets traced ray by ray (Scene::set_single_ray_lanes: the
  // hits of single-ray calls, as path_li_one gets them), every path of a batch of 16 (the most
  // path_li takes: paths move to the first lanes as others end), and every path alone, must be
  // bit for bit what path_li_one computes: the lane code rounds as the scalar code does, and no
  // lane's data reaches another. Scenes with glass, mirrors, glossy plates, point and spot lights
  // (light picks that go to the one-path code), a directional light, an environment and a texture;
  // every strategy and both terminations.
  SceneData lit = test::with_punctual_lights(load_gltf(test::scene_path("cornell-diffuse")));
  Texture checker;
  checker.name = "checker";
  checker.width = checker.height = 2;
  checker.texels = {Color(0.9f, 0.2f, 0.2f), Color(0.2f, 0.9f, 0.2f), Color(0.2f, 0.2f, 0.9f),
                    Color(0.9f, 0.9f, 0.9f)};
  lit.textures.push_back(checker);
  for (Material& m : lit.materials) m.base_color_texture = 0;
  for (size_t i = 0; i < lit.positions.size(); ++i)
    lit.uvs[i] = {lit.positions[i].x * 3.1f, lit.positions[i].z * 2.3f + lit.positions[i].y};
  for (Triangle& t : lit.triangles) t.has_uvs = true;
  struct Case {
    const char* what;
    SceneData data;
    RenderOptions opt;
  };
  std::vector<Case> cases;
  auto add = [&](const char* what, SceneData d, auto tweak) {
    RenderOptions opt;
    opt.method = Method::Path;
    tweak(opt);
    cases.push_back({what, std::move(d), opt});
  };
  const auto none = [](RenderOptions&) {};
  add("cornell-box", load_gltf(test::scene_path("cornell-box")), none);
  add("cornell-box, light sampling only", load_gltf(test::scene_path("cornell-box")),
      [](RenderOptions& o) { o.strategy = Strategy::Light; });
  add("cornell-box, BSDF sampling only", load_gltf(test::scene_path("cornell-box")),
      [](RenderOptions& o) { o.strategy = Strategy::Bsdf; });
  add("cornell-box, fractional termination", load_gltf(test::scene_path("cornell-box")),
      [](RenderOptions& o) { o.termination = Termination::Fractional; });
  add("glossy", load_gltf(test::scene_path("glossy")), none);
  add("veach-mis, max depth 2", load_gltf(test::scene_path("veach-mis")),
      [](RenderOptions& o) { o.max_depth = 2; });
  add("cornell-diffuse with point, spot, directional and environment light and a texture",
      std::move(lit), none);
  for (Case& c : cases) {
    Camera cam = c.data.cameras.front();
    Scene scene(std::move(c.data));
    scene.set_single_ray_lanes(true);
    PerspectiveCamera camera(cam, 16, 16);
    EstimatorContext ctx{scene, c.opt, nullptr};
    auto sampler = make_sampler(SamplerKind::Sobol, 3, 16);
    RayCounts rays, rays_alone, rays_one;
    int differ_packed = 0, differ_alone = 0, total = 0, lit_samples = 0;
    for (uint32_t y = 0; y < 16; ++y)
      for (uint32_t x = 0; x < 16; ++x) {
        std::array<CameraSample, 2 * Scene::kPacketSize> packet;
        for (uint32_t i = 0; i < packet.size(); ++i) {
          CameraSample& s = packet[i];
          sampler->start(x, y, i);
          sampler->seek(dims::kPixel);
          const Vec2 j = sampler->next_2d();
          s.id = {x, y, i};
          s.ray = camera.generate({x + j.x, y + j.y});
          s.traced = (x + y) % 2 == 0;  // half the packets trace their camera rays in path_li
          if (s.traced) s.hit = scene.intersect(s.ray);
        }
        auto alone = packet;
        path_li(ctx, packet, *sampler, rays);
        for (size_t i = 0; i < packet.size(); ++i) {
          path_li(ctx, std::span(&alone[i], 1), *sampler, rays_alone);
          CameraSample s = packet[i];
          if (!s.traced) s.hit = scene.intersect(s.ray);
          const Color want = path_li_one(scene, c.opt, s, *sampler, rays_one);
          ++total;
          if (!(packet[i].radiance == want)) ++differ_packed;
          if (!(alone[i].radiance == want)) ++differ_alone;
          if (!is_black(want)) ++lit_samples;
        }
      }
    EXPECT_EQ(differ_packed, 0) << c.what << ": " << differ_packed << " of " << total
                                << " samples of packets differ";
    EXPECT_EQ(differ_alone, 0) << c.what << ": " << differ_alone << " of " << total
                               << " samples alone differ";
    EXPECT_GT(lit_samples, 10) << c.what << ": all but " << lit_samples << " samples are black";
    // The same rays, too: the engine traces what the reference traces.
    EXPECT_EQ(rays.bounce, rays_one.bounce) << c.what;
    EXPECT_EQ(rays.shadow, rays_one.shadow) << c.what;
    EXPECT_EQ(rays_alone.bounce, rays_one.bounce) << c.what;
    EXPECT_EQ(rays_alone.shadow, rays_one.shadow) << c.what;
  }
}

TEST(AllMethods, FiniteOnEveryShippedScene) {
  for (const char* name :
       {"cornell-box", "cornell-diffuse", "glossy", "furnace-0.95", "furnace-glass"}) {
    SceneData data = load_gltf(test::scene_path(name));
    Camera cam = data.cameras.front();
    Scene scene(std::move(data));
    for (Method m : {Method::Raycast, Method::Whitted, Method::Path, Method::Light}) {
      RenderOptions opt;
      opt.method = m;
      opt.spp = 2;
      RenderResult r = render_scene(scene, cam, 24, 24, opt);
      double sum = 0;
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 24; ++x) {
          Color v = r.film.value(x, y);
          ASSERT_TRUE(is_finite(v)) << name << " " << method_name(m) << " pixel " << x << "," << y;
          ASSERT_GE(min_component(v), 0)
              << name << " " << method_name(m) << " pixel " << x << "," << y;
          sum += average(v);
        }
      EXPECT_GT(sum, 0) << name << " " << method_name(m) << " rendered black";
      EXPECT_EQ(r.stats.to_json()["nonfinite_samples"]["value"].get<double>(), 0)
          << name << " " << method_name(m);
    }
  }
}

}  // namespace
}  // namespace caustic
