#include "core/distribution.h"

#include <cmath>

namespace caustic {

Distribution1D::Distribution1D(std::span<const double> weights) {
  pmf_.resize(weights.size());
  cdf_.resize(weights.size());
  total_ = 0;
  for (double w : weights)
    if (std::isfinite(w) && w > 0) total_ += w;
  if (total_ <= 0) return;
  double run = 0;
  for (size_t i = 0; i < weights.size(); ++i) {
    double w = (std::isfinite(weights[i]) && weights[i] > 0) ? weights[i] : 0.0;
    pmf_[i] = static_cast<float>(w / total_);
    run += w;
    cdf_[i] = static_cast<float>(run / total_);
  }
  // Make the last non-zero bin end exactly at 1 so that u < 1 always finds a bin.
  for (size_t i = weights.size(); i-- > 0;) {
    if (pmf_[i] > 0) {
      for (size_t j = i; j < cdf_.size(); ++j) cdf_[j] = 1.0f;
      break;
    }
  }
}

Distribution1D::Pick Distribution1D::sample(float u) const {
  auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  size_t i = std::min<size_t>(it - cdf_.begin(), cdf_.size() - 1);
  while (pmf_[i] == 0 && i + 1 < cdf_.size()) ++i;  // skip zero bins at equal cdf values
  float lo = i == 0 ? 0.0f : cdf_[i - 1];
  float r = pmf_[i] > 0 ? (u - lo) / pmf_[i] : 0.0f;
  return {static_cast<uint32_t>(i), pmf_[i], std::min(std::max(r, 0.0f), 0x1.fffffep-1f)};
}

}  // namespace caustic
