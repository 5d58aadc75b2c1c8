#include "study/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace caustic::study {

namespace {

void check(const std::vector<Rgb>& repeats, const Reference& ref) {
  if (repeats.size() < 2) throw std::invalid_argument("error figures need at least 2 repeats");
  const size_t n = ref.image.v.size();
  if (ref.variance.size() != n)
    throw std::invalid_argument("reference variance has the wrong size");
  for (const Rgb& r : repeats)
    if (r.width != ref.image.width || r.height != ref.image.height || r.v.size() != n)
      throw std::invalid_argument("a repeat's size differs from the reference's");
}

/// Per-pixel terms (channels averaged) of the three estimators.
struct PixelTerms {
  double mse, bias2, variance, weight;
};

PixelTerms pixel_terms(const std::vector<Rgb>& repeats, const Reference& ref, size_t p) {
  const double r_count = static_cast<double>(repeats.size());
  PixelTerms t{0, 0, 0, 0};
  for (int c = 0; c < 3; ++c) {
    const size_t i = 3 * p + c;
    const double y = ref.image.v[i], v_ref = ref.variance[i];
    double mean = 0, sq_err = 0;
    for (const Rgb& r : repeats) {
      mean += r.v[i];
      sq_err += (r.v[i] - y) * (r.v[i] - y);
    }
    mean /= r_count;
    double ss = 0;
    for (const Rgb& r : repeats) ss += (r.v[i] - mean) * (r.v[i] - mean);
    const double s2 = ss / (r_count - 1);  // unbiased variance of one render's pixel
    t.mse += sq_err / r_count - v_ref;
    t.bias2 += (mean - y) * (mean - y) - s2 / r_count - v_ref;
    t.variance += s2;
    t.weight += 1.0 / (y * y + kRelativeEpsilon);
  }
  t.mse /= 3;
  t.bias2 /= 3;
  t.variance /= 3;
  t.weight /= 3;
  return t;
}

}  // namespace

ErrorFigures error_figures(const std::vector<Rgb>& repeats, const Reference& ref) {
  check(repeats, ref);
  const size_t pixels = ref.image.pixels();
  ErrorFigures f;
  double bias2_sq = 0, var_sq = 0;
  for (size_t p = 0; p < pixels; ++p) {
    PixelTerms t = pixel_terms(repeats, ref, p);
    f.mse += t.mse;
    f.bias2 += t.bias2;
    f.variance += t.variance;
    bias2_sq += t.bias2 * t.bias2;
    var_sq += t.variance * t.variance;
    f.rel_mse += t.mse * t.weight;
    f.rel_bias2 += t.bias2 * t.weight;
    f.rel_variance += t.variance * t.weight;
    for (int c = 0; c < 3; ++c) {
      f.reference_noise += ref.variance[3 * p + c] / 3;
      f.reference_mean += ref.image.v[3 * p + c] / 3;
      for (const Rgb& r : repeats) f.mean += r.v[3 * p + c] / (3.0 * repeats.size());
    }
  }
  const double n = static_cast<double>(pixels);
  f.mse /= n;
  f.bias2 /= n;
  f.variance /= n;
  f.rel_mse /= n;
  f.rel_bias2 /= n;
  f.rel_variance /= n;
  f.reference_noise /= n;
  f.reference_mean /= n;
  f.mean /= n;
  // Standard errors over pixels: sample standard deviation of the per-pixel terms / sqrt(n).
  auto stderr_of = [n](double sum_sq, double mean) {
    if (n < 2) return 0.0;
    double var = std::max(0.0, (sum_sq - n * mean * mean) / (n - 1));
    return std::sqrt(var / n);
  };
  f.bias2_stderr = stderr_of(bias2_sq, f.bias2);
  f.variance_stderr = stderr_of(var_sq, f.variance);
  if (f.bias2_stderr > 0) {
    f.bias2_z = f.bias2 / f.bias2_stderr;
    f.bias2_p = 0.5 * std::erfc(f.bias2_z / std::sqrt(2.0));
  } else {
    f.bias2_z = f.bias2 > 0 ? INFINITY : 0;
    f.bias2_p = f.bias2 > 0 ? 0 : 1;
  }
  f.residual = f.mse - (f.bias2 + f.variance);
  return f;
}

std::vector<double> per_pixel_mse(const std::vector<Rgb>& repeats, const Reference& ref) {
  check(repeats, ref);
  std::vector<double> out(ref.image.pixels());
  for (size_t p = 0; p < out.size(); ++p) out[p] = pixel_terms(repeats, ref, p).mse;
  return out;
}

double loglog_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (size_t i = 0; i < std::min(x.size(), y.size()); ++i) {
    if (!(x[i] > 0 && y[i] > 0) || !std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
    ++n;
  }
  const double d = n * sxx - sx * sx;
  if (n < 2 || !(d > 1e-12 * n * n)) return std::nan("");
  return (n * sxy - sx * sy) / d;
}

}  // namespace caustic::study
