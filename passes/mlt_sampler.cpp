#include "passes/mlt_sampler.h"

#include <cmath>

namespace caustic {

PrimarySampleSpace::PrimarySampleSpace(float sigma, float large_step_probability, uint64_t seed)
    : sigma_(sigma), large_probability_(large_step_probability), rng_(seed, mix64(seed + 1)) {}

void PrimarySampleSpace::reseed(uint64_t seed) { rng_.set_seed(seed, mix64(seed + 1)); }

void PrimarySampleSpace::preset(uint32_t dim, float x) {
  if (dim >= values_.size()) values_.resize(static_cast<size_t>(dim) + 1);
  Value& v = values_[dim];
  v.x = x;
  v.drawn = true;
  v.modified = proposal_;
}

void PrimarySampleSpace::begin_proposal() {
  ++proposal_;
  large_ = rng_.next_float() < large_probability_;
}

void PrimarySampleSpace::accept() {
  if (large_) last_large_ = proposal_;
}

void PrimarySampleSpace::reject() {
  for (Value& v : values_)
    if (v.modified == proposal_ && v.drawn) {
      v.x = v.backup;
      v.drawn = v.backup_drawn;
      v.modified = v.backup_modified;
    }
  --proposal_;
}

float PrimarySampleSpace::normal() {
  // Box-Muller; 1 - u is in (0, 1], so the logarithm is finite.
  const float u1 = 1.0f - rng_.next_float(), u2 = rng_.next_float();
  return std::sqrt(-2.0f * std::log(u1)) * std::cos(2 * kPi * u2);
}

float PrimarySampleSpace::value(uint32_t dim) {
  if (dim >= values_.size()) values_.resize(static_cast<size_t>(dim) + 1);
  Value& v = values_[dim];
  if (v.modified == proposal_ && v.drawn) return v.x;  // already up to date this proposal
  v.backup = v.x;
  v.backup_drawn = v.drawn;
  v.backup_modified = v.modified;
  if (!v.drawn || large_) {
    v.x = rng_.next_float();
  } else {
    const uint64_t since =
        v.modified < last_large_ ? proposal_ - last_large_ : proposal_ - v.modified;
    if (v.modified < last_large_) v.x = rng_.next_float();  // the large step's value
    if (since > 0) {
      v.x += normal() * sigma_ * std::sqrt(static_cast<float>(since));
      v.x -= std::floor(v.x);
      if (!(v.x < 1.0f)) v.x = 0;  // floor's rounding at 1 - 2^-25, and NaN
    }
  }
  v.drawn = true;
  v.modified = proposal_;
  return v.x;
}

}  // namespace caustic
