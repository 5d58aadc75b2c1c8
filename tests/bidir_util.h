// Helpers of the bidirectional tests (bdpt, vcm, mlt, distribution): repeated renders reduced
// to block means, and Welch's t-test per block against another method's blocks.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "render_util.h"
#include "stats.h"

namespace caustic::test {

/// A scene loaded once with its first camera.
struct LoadedTestScene {
  explicit LoadedTestScene(const std::string& name, const std::string& camera = "")
      : data(load_gltf(scene_path(name))) {
    cam = data.cameras.front();
    for (const Camera& c : data.cameras)
      if (c.name == camera) cam = c;
    scene = std::make_unique<Scene>(SceneData(data));
  }
  SceneData data;
  Camera cam;
  std::unique_ptr<Scene> scene;
};

/// Block means of `repeats` renders (seed seed0 + r): values[(block * 3 + channel)] over repeats,
/// blocks of b x b pixels in row-major order.
inline std::vector<std::vector<double>> block_means(const LoadedTestScene& s, int w, int h, int b,
                                                    RenderOptions opt, int repeats,
                                                    uint64_t seed0) {
  std::vector<std::vector<double>> v(static_cast<size_t>(w / b) * (h / b) * 3);
  for (int r = 0; r < repeats; ++r) {
    opt.seed = seed0 + r;
    RenderResult res = render_scene(*s.scene, s.cam, w, h, opt);
    size_t k = 0;
    for (int by = 0; by + b <= h; by += b)
      for (int bx = 0; bx + b <= w; bx += b)
        for (int c = 0; c < 3; ++c) v[k++].push_back(block_mean(res.film, bx, by, b, b, c));
  }
  return v;
}

/// Welch's t-test per block and channel (alpha Sidak-corrected over the blocks tested; blocks
/// that are black in both are skipped), and the power check: over the blocks that hold at
/// least 5 % of the average block's value, the comparisons' standard errors average below
/// `resolution` / 3.5 of the block means (a relative difference of `resolution` shows at about
/// 3.5 sigma in a typical block; a few blocks around small bright highlights are noisier).
/// Returns the number of blocks tested.
inline int expect_blocks_agree(const std::vector<std::vector<double>>& a,
                               const std::vector<std::vector<double>>& b, double alpha,
                               double resolution, const std::string& what) {
  int tested = 0;
  double average = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    const double m = std::max(mean_var(a[k]).mean, mean_var(b[k]).mean);
    if (m > 0) ++tested;
    average += m / static_cast<double>(a.size());
  }
  const double level = sidak(alpha, std::max(tested, 1));
  double relative = 0;
  int bright = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    const MeanVar x = mean_var(a[k]), y = mean_var(b[k]);
    if (!(x.mean > 0 || y.mean > 0)) continue;
    EXPECT_GT(welch_t_test(a[k], b[k]), level)
        << what << ": block " << k / 3 << " channel " << k % 3 << ": " << x.mean << " +- "
        << x.standard_error() << " against " << y.mean << " +- " << y.standard_error();
    const double m = std::max(x.mean, y.mean);
    if (m < 0.05 * average) continue;
    relative += std::hypot(x.standard_error(), y.standard_error()) / m;
    ++bright;
  }
  EXPECT_LT(relative / std::max(bright, 1), resolution / 3.5) << what << ": too noisy to be a test";
  return tested;
}

/// Mean over the three channels and all pixels.
inline double grey_mean(const Film& film) {
  double m = 0;
  for (int c = 0; c < 3; ++c) m += image_mean(film, c) / 3;
  return m;
}

}  // namespace caustic::test
