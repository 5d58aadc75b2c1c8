// bdpt's strategy images (pbrt-v3's visualizestrategies): every (s, t) strategy's share of
// the image, with and without its MIS weight. A strategy alone, unweighted, is an unbiased
// estimate of the paths it can make; weighted, the strategies of one path length sum to that
// length's share of the image. Contributions at a sample's own pixel are added as they come
// (tiles own their pixels); t = 1 splats are kept per tile and merged in tile order, so the
// images are identical at any thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "core/film.h"
#include "passes/bidir.h"
#include "passes/pass.h"

namespace caustic {

class StrategyImages {
 public:
  /// Strategies of paths with at most `max_depth` scattering events (s + t - 2 <= max_depth,
  /// t >= 1), for a width x height image rendered as `tiles` tiles.
  StrategyImages(int width, int height, int max_depth, size_t tiles);

  /// The strategies in order: depth 0 .. max_depth, s = 0 .. depth + 1 within a depth.
  static int index(int s, int t);
  size_t count() const { return strategies_.size(); }

  /// The sink of one tile's samples (one thread at a time per tile).
  StrategySink& tile(size_t i) { return tiles_[i]; }
  /// Adds the tiles' kept splats, in tile order, and empties them.
  void merge_splats();
  /// The images, the camera-side strategies averaged over `samples_per_pixel`, the t = 1 ones
  /// over the number of light paths (samples_per_pixel x width x height).
  std::vector<StrategyImage> develop(double samples_per_pixel) const;

 private:
  struct Accumulator {
    int s = 0, t = 0;
    std::vector<double> weighted, unweighted;  // 3 per pixel
  };
  struct KeptSplat {
    int strategy;
    uint32_t pixel;
    Color unweighted;
    float weight;
  };
  class TileSink final : public StrategySink {
   public:
    explicit TileSink(StrategyImages* owner) : owner_(owner) {}
    void add(int s, int t, uint32_t pixel, Color unweighted, float weight) override;
    std::vector<KeptSplat> splats;

   private:
    StrategyImages* owner_;
  };
  void accumulate(int strategy, uint32_t pixel, Color unweighted, float weight);

  int width_, height_, max_depth_;
  std::vector<Accumulator> strategies_;
  std::vector<TileSink> tiles_;
};

/// A contact sheet of strategy images (one row per path depth, s from left to right, the
/// weighted images on the left half and the unweighted ones on the right), 2-pixel gaps.
Image strategy_contact_sheet(const std::vector<StrategyImage>& images);

}  // namespace caustic
