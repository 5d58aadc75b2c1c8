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

namespace {

/// An item's weight as the alias table counts it: negative or non-finite weights are zero.
double usable_weight(double w) { return std::isfinite(w) && w > 0 ? w : 0.0; }

double usable_total(std::span<const double> weights) {
  double total = 0;
  for (double w : weights) total += usable_weight(w);
  return total;
}

/// The alias table's columns: per bin, its item's probability, the probability q of keeping
/// the item, and the item the rest of the bin gives.
struct AliasColumns {
  std::vector<float> pmf;
  std::vector<double> q;
  std::vector<uint32_t> alias;
};

/// What Vose's pairing leaves over is 1 up to rounding: those bins keep their item. A
/// zero-weight item left here by rounding must still never be picked: it gives its bin to
/// any positive item.
void settle_leftovers(AliasColumns& c, const std::vector<uint32_t>& small,
                      const std::vector<uint32_t>& large) {
  for (uint32_t i : large) c.q[i] = 1;
  uint32_t positive = 0;
  while (c.pmf[positive] == 0) ++positive;
  for (uint32_t i : small) {
    c.q[i] = c.pmf[i] > 0 ? 1 : 0;
    c.alias[i] = positive;
  }
}

/// Vose: scaled probabilities p_i n; bins below 1 are filled up by items above 1. Requires
/// total > 0 (the sum of the usable weights).
AliasColumns vose_columns(std::span<const double> weights, double total) {
  const size_t n = weights.size();
  AliasColumns c{std::vector<float>(n), std::vector<double>(n, 1.0), std::vector<uint32_t>(n, 0)};
  std::vector<double> scaled(n);
  std::vector<uint32_t> small, large;
  for (size_t i = 0; i < n; ++i) {
    const double w = usable_weight(weights[i]);
    c.pmf[i] = static_cast<float>(w / total);
    scaled[i] = w / total * static_cast<double>(n);
    (scaled[i] < 1 ? small : large).push_back(static_cast<uint32_t>(i));
  }
  while (!small.empty() && !large.empty()) {
    const uint32_t s = small.back(), l = large.back();
    small.pop_back();
    c.q[s] = scaled[s];
    c.alias[s] = l;
    scaled[l] -= 1 - scaled[s];
    if (scaled[l] < 1) {
      large.pop_back();
      small.push_back(l);
    }
  }
  settle_leftovers(c, small, large);
  return c;
}

}  // namespace

AliasTable::AliasTable(std::span<const double> weights) {
  const double total = usable_total(weights);
  if (!(total > 0) || weights.empty()) return;
  const AliasColumns c = vose_columns(weights, total);
  bins_.resize(weights.size());
  for (size_t i = 0; i < bins_.size(); ++i) {
    bins_[i].pmf = c.pmf[i];
    bins_[i].q = c.q[i];
    bins_[i].alias = c.q[i] >= 1 ? static_cast<uint32_t>(i) : c.alias[i];
  }
  for (Bin& b : bins_) {
    b.alias_pmf = bins_[b.alias].pmf;
    b.inv_q = b.q > 0 ? 1 / b.q : 0;
    b.inv_rest = b.q < 1 ? 1 / (1 - b.q) : 0;
  }
}

}  // namespace caustic
