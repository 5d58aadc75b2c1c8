// Discrete distribution over n items with weights, sampled by inverting the CDF.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

namespace caustic {

class Distribution1D {
 public:
  Distribution1D() = default;
  /// Negative or non-finite weights count as zero.
  explicit Distribution1D(std::span<const double> weights);

  bool empty() const { return total_ <= 0; }
  size_t size() const { return pmf_.size(); }
  double total() const { return total_; }
  float pmf(size_t i) const { return i < pmf_.size() ? pmf_[i] : 0.0f; }

  struct Pick {
    uint32_t index;
    float pmf;
    float u_remapped;  // u rescaled into [0,1) inside the chosen bin, for reuse
  };
  /// Requires !empty().
  Pick sample(float u) const;

 private:
  std::vector<float> cdf_;  // cdf_[i] = P(index <= i); last entry is 1
  std::vector<float> pmf_;
  double total_ = 0;
};

}  // namespace caustic
