// Discrete distributions over n items with weights: Distribution1D inverts the CDF (binary
// search, monotone in u: keeps a sampler's stratification), AliasTable picks in constant
// time (Walker's alias method, Vose's construction), for light choice on every path vertex.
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

/// Walker's alias method: n bins of probability 1/n each; bin i keeps item i with
/// probability q[i] and otherwise gives its alias. One multiply, one compare, no search.
class AliasTable {
 public:
  AliasTable() = default;
  /// Negative or non-finite weights count as zero; zero-weight items are never picked.
  explicit AliasTable(std::span<const double> weights);

  bool empty() const { return bins_.empty(); }
  size_t size() const { return bins_.size(); }

  struct Pick {
    uint32_t index;
    float pmf;  // the item's probability (its weight over the total)
  };
  /// u in [0, 1). Requires !empty(). The bin is floor(u n); the rest of u decides within
  /// it, so with n items about 24 - log2(n) bits of u remain for that decision.
  /// sample(u), and u's remainder within the pick as a fresh uniform number in [0, 1): the
  /// pick uses up only part of u's precision, and a stratified u stays stratified within each
  /// item (sample reuse, as Mitsuba's DiscreteDistribution::sample_reuse).
  struct Reused {
    Pick pick;
    float u;
  };
  Reused sample_reuse(float u) const {
    const double x = static_cast<double>(u) * bins_.size();
    const size_t i = std::min(static_cast<size_t>(x), bins_.size() - 1);
    const Bin& b = bins_[i];
    const double f = x - static_cast<double>(i);
    if (f < b.q) return {{static_cast<uint32_t>(i), b.pmf}, below_one(f * b.inv_q)};
    return {{b.alias, b.alias_pmf}, below_one((f - b.q) * b.inv_rest)};
  }
  Pick sample(float u) const { return sample_reuse(u).pick; }

 private:
  static float below_one(double v) { return std::min(static_cast<float>(v), 0x1.fffffep-1f); }
  struct Bin {
    double q = 1;  // probability of keeping item i in bin i
    double inv_q = 1,
           inv_rest = 0;  // 1 / q and 1 / (1 - q) (0 where q is 0 or 1 and the branch never runs)
    uint32_t alias = 0;   // the item the rest of the bin gives
    float pmf = 0, alias_pmf = 0;
  };
  std::vector<Bin> bins_;
};

}  // namespace caustic
