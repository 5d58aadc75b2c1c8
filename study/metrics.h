// Error figures of R repeated renders against a reference: MSE, bias², variance, each from its
// own estimator, so that MSE = bias² + variance can be checked rather than assumed. The
// estimators are stated in docs/study.md.
#pragma once

#include <string>
#include <vector>

namespace caustic::study {

/// Linear RGB radiance (W m^-2 sr^-1), row-major, top row first, 3 values per pixel.
struct Rgb {
  int width = 0, height = 0;
  std::vector<double> v;
  size_t pixels() const { return static_cast<size_t>(width) * height; }
};

/// The image the repeats are measured against. `variance` is the variance of each reference
/// value as an estimate of the exact pixel (per channel; zeros for an analytic answer, and
/// zeros with noise_known = false for a file without a variance layer).
struct Reference {
  Rgb image;
  std::vector<double> variance;
  bool noise_known = true;
};

/// Squared errors are in radiance² ((W m^-2 sr^-1)²), averaged over pixels and channels;
/// rel_* divide each pixel's term by (reference² + kRelativeEpsilon).
struct ErrorFigures {
  double mse = 0;    // mean over repeats of the squared error, minus reference noise
  double bias2 = 0;  // (mean of repeats - reference)², minus the mean's and reference's noise
  double bias2_stderr = 0;  // standard error of bias2 (pixels as independent samples)
  double bias2_z = 0;       // bias2 / bias2_stderr
  double bias2_p = 1;       // one-sided p-value of H0: bias² = 0
  double variance = 0;      // mean over pixels of the unbiased variance across repeats
  double variance_stderr = 0;
  double rel_mse = 0, rel_bias2 = 0, rel_variance = 0;
  double residual = 0;         // mse - (bias2 + variance), as computed (round-off only)
  double reference_noise = 0;  // mean reference variance, subtracted from mse and bias2
  double mean = 0;             // mean of the repeats' pixel values
  double reference_mean = 0;
};

inline constexpr double kRelativeEpsilon = 1e-2;  // radiance², keeps dark pixels finite

/// The least-squares slope of log(y) against log(x) over the points with x > 0 and y > 0
/// (MSE against seconds: -1 for an unbiased estimator at a fixed cost per sample, about
/// -2/3 for progressive photon mapping at alpha = 2/3, 0 once bias dominates). NaN with fewer
/// than two such points or a single x.
double loglog_slope(const std::vector<double>& x, const std::vector<double>& y);

/// `repeats` must hold at least 2 images of the reference's size. Throws std::invalid_argument.
ErrorFigures error_figures(const std::vector<Rgb>& repeats, const Reference& ref);

/// Per-pixel MSE estimate (channels averaged; the same estimator as ErrorFigures::mse), for the
/// false-colour error maps.
std::vector<double> per_pixel_mse(const std::vector<Rgb>& repeats, const Reference& ref);

}  // namespace caustic::study
