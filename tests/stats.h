// Statistical helpers shared by the tests: p-values for chi-square, Student t and normal
// statistics, a chi-square goodness-of-fit test with low-count bins merged, and a Welch t-test.
// Every test states its significance level; with fixed seeds the outcome is deterministic.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

namespace caustic::test {

/// Regularised lower incomplete gamma P(a, x).
inline double gamma_p(double a, double x) {
  if (x <= 0) return 0;
  double gln = std::lgamma(a);
  if (x < a + 1) {  // series
    double sum = 1.0 / a, del = sum, ap = a;
    for (int n = 0; n < 10000; ++n) {
      ap += 1;
      del *= x / ap;
      sum += del;
      if (std::fabs(del) < std::fabs(sum) * 1e-15) break;
    }
    return sum * std::exp(-x + a * std::log(x) - gln);
  }
  // continued fraction (Lentz) for Q, then P = 1 - Q
  double b = x + 1 - a, c = 1e300, d = 1 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::fabs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::fabs(c) < 1e-300) c = 1e-300;
    d = 1 / d;
    double del = d * c;
    h *= del;
    if (std::fabs(del - 1) < 1e-15) break;
  }
  return 1 - std::exp(-x + a * std::log(x) - gln) * h;
}

/// P(X >= x) for X ~ chi-square with `dof` degrees of freedom.
inline double chi2_survival(double x, double dof) { return 1 - gamma_p(dof / 2, x / 2); }

/// Regularised incomplete beta I_x(a, b) (continued fraction).
inline double beta_inc(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  auto cf = [](double a, double b, double x) {
    double qab = a + b, qap = a + 1, qam = a - 1, c = 1, d = 1 - qab * x / qap;
    if (std::fabs(d) < 1e-300) d = 1e-300;
    d = 1 / d;
    double h = d;
    for (int m = 1; m < 10000; ++m) {
      int m2 = 2 * m;
      double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
      d = 1 + aa * d;
      if (std::fabs(d) < 1e-300) d = 1e-300;
      c = 1 + aa / c;
      if (std::fabs(c) < 1e-300) c = 1e-300;
      d = 1 / d;
      h *= d * c;
      aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
      d = 1 + aa * d;
      if (std::fabs(d) < 1e-300) d = 1e-300;
      c = 1 + aa / c;
      if (std::fabs(c) < 1e-300) c = 1e-300;
      d = 1 / d;
      double del = d * c;
      h *= del;
      if (std::fabs(del - 1) < 1e-15) break;
    }
    return h;
  };
  double bt = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) +
                       b * std::log(1 - x));
  if (x < (a + 1) / (a + b + 2)) return bt * cf(a, b, x) / a;
  return 1 - bt * cf(b, a, 1 - x) / b;
}

/// Two-sided p-value of a Student t statistic with `dof` degrees of freedom.
inline double t_two_sided_p(double t, double dof) {
  return beta_inc(dof / 2, 0.5, dof / (dof + t * t));
}

/// Two-sided p-value of a standard normal statistic.
inline double z_two_sided_p(double z) { return std::erfc(std::fabs(z) / std::sqrt(2.0)); }

struct MeanVar {
  double mean = 0, var = 0;  // sample mean and unbiased sample variance
  size_t n = 0;
  double standard_error() const { return std::sqrt(var / std::max<size_t>(n, 1)); }
};
inline MeanVar mean_var(const std::vector<double>& v) {
  MeanVar r;
  r.n = v.size();
  if (v.empty()) return r;
  r.mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double s = 0;
  for (double x : v) s += (x - r.mean) * (x - r.mean);
  r.var = v.size() > 1 ? s / (v.size() - 1) : 0;
  return r;
}

/// One-sample t-test of H0: mean == mu. Returns the two-sided p-value.
inline double t_test_one_sample(const std::vector<double>& v, double mu) {
  MeanVar m = mean_var(v);
  double se = m.standard_error();
  if (se == 0) return m.mean == mu ? 1.0 : 0.0;
  return t_two_sided_p((m.mean - mu) / se, static_cast<double>(m.n - 1));
}

/// Welch's two-sample t-test of equal means. Returns the two-sided p-value.
inline double welch_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  MeanVar x = mean_var(a), y = mean_var(b);
  double va = x.var / x.n, vb = y.var / y.n, se = std::sqrt(va + vb);
  if (se == 0) return x.mean == y.mean ? 1.0 : 0.0;
  double dof = (va + vb) * (va + vb) / (va * va / (x.n - 1) + vb * vb / (y.n - 1));
  return t_two_sided_p((x.mean - y.mean) / se, dof);
}

struct ChiSquareResult {
  double statistic = 0, p_value = 1;
  int dof = 0;
  std::string message;
};

/// Pearson chi-square goodness of fit of observed counts against expected counts (same
/// total up to integration error). Bins with expected count below `min_expected` are pooled
/// (in order of increasing expectation) until the pool reaches it, as in pbrt's and Mitsuba's
/// tests; an observation in a bin of (numerically) zero expectation fails outright.
inline ChiSquareResult chi_square(const std::vector<double>& observed,
                                  const std::vector<double>& expected, double min_expected = 5.0) {
  ChiSquareResult r;
  std::vector<size_t> order(observed.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return expected[a] < expected[b]; });
  double pooled_obs = 0, pooled_exp = 0;
  int cells = 0;
  for (size_t i : order) {
    if (expected[i] <= 1e-9 * observed.size()) {
      if (observed[i] > 0) {
        r.p_value = 0;
        r.message = "observation in bin " + std::to_string(i) + " whose expected count is 0";
        return r;
      }
      continue;
    }
    if (expected[i] < min_expected) {
      pooled_obs += observed[i];
      pooled_exp += expected[i];
      if (pooled_exp >= min_expected) {
        r.statistic += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
        ++cells;
        pooled_obs = pooled_exp = 0;
      }
      continue;
    }
    r.statistic += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
    ++cells;
  }
  if (pooled_exp > 0) {
    r.statistic += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
    ++cells;
  }
  r.dof = cells - 1;
  if (r.dof < 1) {
    r.message = "too few cells for a chi-square test";
    r.p_value = 0;
    return r;
  }
  r.p_value = chi2_survival(r.statistic, r.dof);
  r.message = "chi2 = " + std::to_string(r.statistic) + ", dof = " + std::to_string(r.dof) +
              ", p = " + std::to_string(r.p_value);
  return r;
}

/// Significance levels, with the Sidak correction for a family of `tests` tests.
inline double sidak(double alpha, int tests) { return 1 - std::pow(1 - alpha, 1.0 / tests); }

}  // namespace caustic::test
