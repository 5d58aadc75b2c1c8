// The progressive photon-mapping rules, shared by every consistent estimator (progressive
// pm, sppm, vcm): the global radius schedule of Knaus and Zwicker (2011) and the per-point
// statistics update of stochastic progressive photon mapping (Hachisuka and Jensen 2009).
//
// Radius schedule: pass i (1-based) uses r_i with r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1), so
// r_i^2 = r_1^2 Gamma(i + alpha) / (Gamma(1 + alpha) Gamma(i + 1)) ~ r_1^2 i^(alpha - 1) /
// Gamma(1 + alpha). With alpha in (0, 1) the radius shrinks slowly enough that the variance
// of the running mean still falls (as i^-alpha) while its bias vanishes (as i^(alpha - 1));
// alpha = 1 keeps the radius fixed. The closed form lets any pass be computed on its own
// (a farm node rendering passes A..B).
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace caustic {

/// The default alpha (Hachisuka et al. 2008, Knaus and Zwicker 2011): 2/3.
inline constexpr double kDefaultAlpha = 2.0 / 3.0;

/// Throws std::invalid_argument unless alpha is in (0, 1].
inline void validate_alpha(double alpha) {
  if (!(alpha > 0 && alpha <= 1))
    throw std::invalid_argument("alpha must be in (0, 1], got " + std::to_string(alpha));
}

/// r_i^2 / r_1^2 for pass i >= 1: Gamma(i + alpha) / (Gamma(1 + alpha) Gamma(i + 1)), in
/// double through lgamma (exact to ~1e-13 relative for any pass count).
inline double progressive_radius2_scale(uint64_t pass, double alpha) {
  if (pass <= 1 || alpha == 1) return 1.0;
  const double i = static_cast<double>(pass);
  return std::exp(std::lgamma(i + alpha) - std::lgamma(1 + alpha) - std::lgamma(i + 1));
}

/// The seed of photon pass `pass` (1-based): the render's seed for the first pass (one pass is
/// the one-pass estimator exactly), a hash of (seed, pass) for the others.
inline uint64_t progressive_pass_seed(uint64_t seed, uint64_t pass) {
  if (pass <= 1) return seed;
  auto mix = [](uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  return mix(seed ^ mix(0x7061737300000000ULL + pass));
}

/// SPPM's statistics of one visible point (Hachisuka and Jensen 2009): photons counted so far
/// (n), accumulated flux (tau, already scaled to the current radius) and squared radius (r2).
struct ProgressiveStats {
  double n = 0;
  double tau[3] = {0, 0, 0};
  double r2 = 0;
};

/// Folds one photon pass into the statistics: m photons landed within the radius, bringing
/// `flux` (BSDF-weighted photon powers, per channel). N' = N + alpha M, R'^2 = R^2 N' / (N + M),
/// tau' = (tau + flux) R'^2 / R^2. A pass with no photon changes nothing.
inline void progressive_update(ProgressiveStats& s, double m, const double flux[3], double alpha) {
  if (!(m > 0)) return;
  const double n_new = s.n + alpha * m;
  const double ratio = n_new / (s.n + m);
  s.r2 *= ratio;
  for (int c = 0; c < 3; ++c) s.tau[c] = (s.tau[c] + flux[c]) * ratio;
  s.n = n_new;
}

}  // namespace caustic
