#include "passes/strategy_images.h"

#include <algorithm>

namespace caustic {

int StrategyImages::index(int s, int t) {
  const int depth = s + t - 2;  // strategies before this depth: sum of (d + 2) for d < depth
  return depth * (depth + 3) / 2 + s;
}

StrategyImages::StrategyImages(int width, int height, int max_depth, size_t tiles)
    : width_(width), height_(height), max_depth_(max_depth) {
  const size_t values = static_cast<size_t>(width) * height * 3;
  for (int depth = 0; depth <= max_depth; ++depth)
    for (int s = 0; s <= depth + 1; ++s)
      strategies_.push_back(
          {s, depth + 2 - s, std::vector<double>(values, 0.0), std::vector<double>(values, 0.0)});
  tiles_.reserve(tiles);
  for (size_t i = 0; i < tiles; ++i) tiles_.emplace_back(this);
}

void StrategyImages::accumulate(int strategy, uint32_t pixel, Color unweighted, float weight) {
  Accumulator& a = strategies_[strategy];
  for (int c = 0; c < 3; ++c) {
    a.unweighted[pixel * 3 + c] += unweighted[c];
    a.weighted[pixel * 3 + c] += unweighted[c] * weight;
  }
}

void StrategyImages::TileSink::add(int s, int t, uint32_t pixel, Color unweighted, float weight) {
  if (s + t - 2 > owner_->max_depth_ || !is_finite(unweighted)) return;
  const int i = index(s, t);
  if (t == 1)
    splats.push_back({i, pixel, unweighted, weight});
  else
    owner_->accumulate(i, pixel, unweighted, weight);
}

void StrategyImages::merge_splats() {
  for (TileSink& t : tiles_) {
    for (const KeptSplat& s : t.splats) accumulate(s.strategy, s.pixel, s.unweighted, s.weight);
    t.splats.clear();
  }
}

std::vector<StrategyImage> StrategyImages::develop(double samples_per_pixel) const {
  std::vector<StrategyImage> out;
  const double light_paths = samples_per_pixel * width_ * height_;
  for (const Accumulator& a : strategies_) {
    const double scale = 1 / std::max(a.t == 1 ? light_paths : samples_per_pixel, 1.0);
    StrategyImage img{a.s, a.t, {width_, height_, {"R", "G", "B"}, {}, {}}, {}};
    img.unweighted = img.weighted;
    img.weighted.pixels.resize(a.weighted.size());
    img.unweighted.pixels.resize(a.unweighted.size());
    for (size_t i = 0; i < a.weighted.size(); ++i) {
      img.weighted.pixels[i] = static_cast<float>(a.weighted[i] * scale);
      img.unweighted.pixels[i] = static_cast<float>(a.unweighted[i] * scale);
    }
    out.push_back(std::move(img));
  }
  return out;
}

Image strategy_contact_sheet(const std::vector<StrategyImage>& images) {
  constexpr int kGap = 2;
  if (images.empty()) return {};
  const int w = images.front().weighted.width, h = images.front().weighted.height;
  int depths = 0;
  for (const StrategyImage& s : images) depths = std::max(depths, s.s + s.t - 1);
  const int columns = depths + 1;  // the deepest row has depth + 2 strategies
  const int half = columns * (w + kGap);
  Image sheet{2 * half + kGap, depths * (h + kGap), {"R", "G", "B"}, {}, {}};
  sheet.pixels.assign(static_cast<size_t>(sheet.width) * sheet.height * 3, 0.0f);
  for (const StrategyImage& s : images) {
    const int row = s.s + s.t - 2;
    for (int side = 0; side < 2; ++side) {
      const Image& img = side == 0 ? s.weighted : s.unweighted;
      const int x0 = side * (half + kGap) + s.s * (w + kGap), y0 = row * (h + kGap);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          for (int c = 0; c < 3; ++c)
            sheet.pixels[(static_cast<size_t>(y0 + y) * sheet.width + x0 + x) * 3 + c] =
                img.at(x, y, c);
    }
  }
  return sheet;
}

}  // namespace caustic
