// tests/stats.h against known values: every p-value in the suite goes through these functions.
// The reference figures are tabulated quantiles (chi-square, Student t and normal critical
// values, as printed in statistics tables to more digits), closed forms (the chi-square
// survival for 1, 2 and 3 degrees of freedom, the t distribution for 1 and 2, the incomplete
// gamma and beta at integer arguments as Poisson and binomial sums) and, where neither exists,
// values computed with mpmath at 30 digits (gammainc, betainc), written here to 16 digits.
// Tolerance: 1e-9 absolute on p-values where the reference is exact, else 1e-6 as the
// issue asks; the functions themselves converge to about 1e-14.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "stats.h"

namespace caustic::test {
namespace {

constexpr double kTol = 1e-6;

// Closed forms, independent of stats.h's series and continued fractions.

/// Q(k, x) = 1 - P(k, x) for integer k: the Poisson probability of fewer than k events.
double poisson_q(int k, double x) {
  double term = std::exp(-x), sum = 0;
  for (int i = 0; i < k; ++i) {
    sum += term;
    term *= x / (i + 1);
  }
  return sum;
}

/// I_x(a, b) for integers a, b >= 1: P(Binomial(a + b - 1, x) >= a).
double binomial_tail(int a, int b, double x) {
  const int n = a + b - 1;
  double sum = 0;
  for (int j = a; j <= n; ++j)
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0) +
                    j * std::log(x) + (n - j) * std::log1p(-x));
  return sum;
}

TEST(Stats, GammaPMatchesClosedForms) {
  // P(1, x) = 1 - e^-x; P(1/2, x) = erf(sqrt(x)); integer a: 1 - Poisson(x) below a. Both
  // branches: the series (x < a + 1) and the continued fraction (x >= a + 1).
  for (double x : {1e-3, 0.1, 0.5, 1.0, 1.99, 2.01, 5.0, 20.0, 60.0}) {
    EXPECT_NEAR(gamma_p(1, x), -std::expm1(-x), 1e-12) << x;
    EXPECT_NEAR(gamma_p(0.5, x), std::erf(std::sqrt(x)), 1e-12) << x;
    for (int a : {2, 3, 7, 30})
      EXPECT_NEAR(gamma_p(a, x), 1 - poisson_q(a, x), 1e-12) << "a " << a << ", x " << x;
  }
  EXPECT_EQ(gamma_p(2.5, 0), 0);
  EXPECT_EQ(gamma_p(2.5, -1), 0);
}

TEST(Stats, GammaPMatchesMpmath) {
  // mpmath.gammainc(a, 0, x, regularized=True) at 30 digits.
  EXPECT_NEAR(gamma_p(100, 100), 0.5132987982791487, kTol);
  EXPECT_NEAR(gamma_p(0.5, 2), 0.9544997361036416, kTol);
  EXPECT_NEAR(gamma_p(3, 1), 0.0803013970713942, kTol);
  EXPECT_NEAR(gamma_p(3, 10), 0.9972306042844884, kTol);
  EXPECT_NEAR(gamma_p(2.5, 0.3), 0.0119967572059063, kTol);
  EXPECT_NEAR(gamma_p(7.5, 12), 0.9349065136011694, kTol);
  EXPECT_NEAR(gamma_p(1000, 1050), 0.9413288886226819, kTol);
}

TEST(Stats, ChiSquareSurvivalAtTabulatedQuantiles) {
  // Upper 5% and 1% points of the chi-square distribution (statistics tables, e.g. NIST's
  // Engineering Statistics Handbook 1.3.6.7.4, here to 16 digits).
  struct Row {
    double dof, x, p;
  };
  for (Row r : {Row{1, 3.841458820694124, 0.05}, Row{2, 5.991464547107979, 0.05},
                Row{3, 7.814727903251178, 0.05}, Row{5, 11.070497693516351, 0.05},
                Row{10, 18.307038053275146, 0.05}, Row{30, 43.77297182574219, 0.05},
                Row{100, 124.34211340400407, 0.05}, Row{10, 23.209251158954356, 0.01}})
    EXPECT_NEAR(chi2_survival(r.x, r.dof), r.p, kTol) << r.dof << " dof at " << r.x;
}

TEST(Stats, ChiSquareSurvivalMatchesClosedForms) {
  for (double x : {0.01, 0.5, 1.0, 3.0, 7.5, 15.0, 40.0}) {
    // 1 dof: erfc(sqrt(x / 2)); 2 dof: e^(-x / 2); 3 dof: erfc(sqrt(x / 2)) + sqrt(2x / pi)
    // e^(-x / 2); 2k dof: the Poisson sum.
    EXPECT_NEAR(chi2_survival(x, 1), std::erfc(std::sqrt(x / 2)), 1e-12) << x;
    EXPECT_NEAR(chi2_survival(x, 2), std::exp(-x / 2), 1e-12) << x;
    EXPECT_NEAR(
        chi2_survival(x, 3),
        std::erfc(std::sqrt(x / 2)) + std::sqrt(2 * x / std::numbers::pi) * std::exp(-x / 2), 1e-12)
        << x;
    EXPECT_NEAR(chi2_survival(x, 16), poisson_q(8, x / 2), 1e-12) << x;
  }
  EXPECT_EQ(chi2_survival(0, 4), 1);
}

TEST(Stats, BetaIncMatchesClosedForms) {
  for (double x : {1e-4, 0.05, 0.3, 0.5, 0.77, 0.999}) {
    // I_x(a, 1) = x^a; I_x(1, b) = 1 - (1 - x)^b; integer a, b: a binomial tail. Both sides
    // of the continued fraction's switch at x = (a + 1) / (a + b + 2).
    EXPECT_NEAR(beta_inc(3.5, 1, x), std::pow(x, 3.5), 1e-12) << x;
    EXPECT_NEAR(beta_inc(1, 4.5, x), 1 - std::pow(1 - x, 4.5), 1e-12) << x;
    for (auto [a, b] : {std::pair{2, 3}, std::pair{5, 5}, std::pair{12, 2}, std::pair{1, 20}})
      EXPECT_NEAR(beta_inc(a, b, x), binomial_tail(a, b, x), 1e-12)
          << "a " << a << ", b " << b << ", x " << x;
    // Symmetry: I_x(a, b) = 1 - I_{1-x}(b, a).
    EXPECT_NEAR(beta_inc(2.5, 7.5, x), 1 - beta_inc(7.5, 2.5, 1 - x), 1e-12) << x;
  }
  EXPECT_NEAR(beta_inc(4, 4, 0.5), 0.5, 1e-12);
  // I_x(1/2, 1/2) = (2 / pi) asin(sqrt(x)) (the arcsine distribution).
  EXPECT_NEAR(beta_inc(0.5, 0.5, 0.3), 2 / std::numbers::pi * std::asin(std::sqrt(0.3)), 1e-12);
  EXPECT_EQ(beta_inc(2, 3, 0), 0);
  EXPECT_EQ(beta_inc(2, 3, 1), 1);
}

TEST(Stats, BetaIncMatchesMpmath) {
  // mpmath.betainc(a, b, 0, x, regularized=True) at 30 digits.
  EXPECT_NEAR(beta_inc(2, 3, 0.4), 0.5248, kTol);
  EXPECT_NEAR(beta_inc(10, 2, 0.9), 0.6973568802, kTol);
  EXPECT_NEAR(beta_inc(2.5, 7.5, 0.2), 0.4012386982471916, kTol);
  EXPECT_NEAR(beta_inc(50, 0.5, 0.999), 0.7523690199653767, kTol);
  EXPECT_NEAR(beta_inc(200, 80, 0.7), 0.2937468875076679, kTol);
}

TEST(Stats, StudentTAtTabulatedCriticalValues) {
  // Two-sided 5% and 1% critical values of Student's t (statistics tables, to 16 digits).
  struct Row {
    double dof, t, p;
  };
  for (Row r : {Row{1, 12.706204736174698, 0.05}, Row{2, 4.302652729749464, 0.05},
                Row{5, 2.570581835636314, 0.05}, Row{10, 2.2281388519862744, 0.05},
                Row{30, 2.0422724563012373, 0.05}, Row{5, 4.032142983557536, 0.01},
                Row{7, 3.4994832973505023, 0.01}, Row{10, 3.169272667175838, 0.01}}) {
    EXPECT_NEAR(t_two_sided_p(r.t, r.dof), r.p, kTol) << r.dof << " dof at " << r.t;
    EXPECT_NEAR(t_two_sided_p(-r.t, r.dof), r.p, kTol) << "symmetric";
  }
  // Closed forms: 1 dof (Cauchy) 1 - (2 / pi) atan|t|; 2 dof 1 - |t| / sqrt(2 + t^2).
  for (double t : {0.0, 0.3, 1.0, 2.5, 10.0, 100.0}) {
    EXPECT_NEAR(t_two_sided_p(t, 1), 1 - 2 / std::numbers::pi * std::atan(t), 1e-12) << t;
    EXPECT_NEAR(t_two_sided_p(t, 2), 1 - t / std::sqrt(2 + t * t), 1e-12) << t;
  }
  // Many degrees of freedom: the normal.
  EXPECT_NEAR(t_two_sided_p(1.959963984540054, 1e7), 0.05, kTol);
}

TEST(Stats, NormalTailAtTabulatedCriticalValues) {
  EXPECT_NEAR(z_two_sided_p(1.959963984540054), 0.05, 1e-12);
  EXPECT_NEAR(z_two_sided_p(-2.5758293035489004), 0.01, 1e-12);
  EXPECT_NEAR(z_two_sided_p(3.2905267314919255), 0.001, 1e-12);
  EXPECT_NEAR(z_two_sided_p(0), 1, 1e-15);
}

TEST(Stats, MeanVarAndOneSampleT) {
  const std::vector<double> v = {2.1, 1.9, 2.4, 2.0, 2.3, 1.8, 2.2};
  MeanVar m = mean_var(v);
  EXPECT_NEAR(m.mean, 2.1, 1e-12);
  EXPECT_NEAR(m.var, 0.0466666666666667, 1e-12);  // 0.28 / 6
  EXPECT_EQ(m.n, 7u);
  // t = 0.1 / sqrt(0.28 / 42) = 1.2247..., 6 dof: p (mpmath) 0.266569703380069.
  EXPECT_NEAR(t_test_one_sample(v, 2.0), 0.266569703380069, kTol);
  EXPECT_EQ(t_test_one_sample({3, 3, 3}, 3), 1);
  EXPECT_EQ(t_test_one_sample({3, 3, 3}, 2), 0);
}

TEST(Stats, WelchTTest) {
  // Equal sizes and variances: dof = 2 (n - 1) = 2; t = -3 / sqrt(2); the closed form of 2 dof.
  EXPECT_NEAR(welch_t_test({0, 2}, {3, 5}), 1 - 3 / std::sqrt(2.0) / std::sqrt(2 + 4.5), 1e-12);
  // Unequal sizes and variances (computed by hand and with mpmath): means 3.18 and 6.571429,
  // variances of the means 0.3662 and 0.7715, t = -3.179717, Welch-Satterthwaite dof 9.997179,
  // p = 0.009827546737820792.
  const std::vector<double> a = {1.2, 3.4, 2.2, 5.1, 4.0}, b = {6.3, 2.9, 8.8, 7.1, 5.5, 9.4, 6.0};
  EXPECT_NEAR(welch_t_test(a, b), 0.009827546737820792, kTol);
  EXPECT_NEAR(welch_t_test(b, a), 0.009827546737820792, kTol);
  EXPECT_EQ(welch_t_test({1, 1}, {1, 1, 1}), 1);
  EXPECT_EQ(welch_t_test({1, 1}, {2, 2, 2}), 0);
}

TEST(Stats, ChiSquareGoodnessOfFit) {
  // No pooling: (10 - 20)^2 / 20 + 0 + (30 - 20)^2 / 20 = 10 over 2 dof, p = e^-5.
  ChiSquareResult r = chi_square({10, 20, 30}, {20, 20, 20});
  EXPECT_NEAR(r.statistic, 10, 1e-12);
  EXPECT_EQ(r.dof, 2);
  EXPECT_NEAR(r.p_value, std::exp(-5.0), 1e-12);
  // Pooling in order of increasing expectation: the bins expecting 1, 2 and 3 merge into one
  // cell (observed 8, expected 6) once the pool reaches 5; then 44 and 50 on their own:
  // 4 / 6 + 0 + 4 / 50 over 3 cells, 2 dof.
  r = chi_square({44, 2, 48, 1, 5}, {44, 1, 50, 2, 3});
  EXPECT_NEAR(r.statistic, 4.0 / 6 + 4.0 / 50, 1e-12);
  EXPECT_EQ(r.dof, 2);
  EXPECT_NEAR(r.p_value, std::exp(-(4.0 / 6 + 4.0 / 50) / 2), 1e-12);
  // A pool still short of 5 at the end is a cell of its own: (3 - 2)^2 / 2 + (47 - 48)^2 / 48.
  r = chi_square({0, 3, 50, 47}, {1, 1, 50, 48});
  EXPECT_NEAR(r.statistic, 0.5 + 1.0 / 48, 1e-12);
  EXPECT_EQ(r.dof, 2);
  // A bin of zero expectation: skipped when empty, an outright failure when not.
  r = chi_square({10, 0, 30}, {20, 0, 20});
  EXPECT_NEAR(r.statistic, 10, 1e-12);
  EXPECT_EQ(r.dof, 1);
  EXPECT_NEAR(r.p_value, std::erfc(std::sqrt(5.0)), 1e-12);
  r = chi_square({10, 1, 30}, {20, 0, 21});
  EXPECT_EQ(r.p_value, 0);
  EXPECT_NE(r.message.find("expected count is 0"), std::string::npos) << r.message;
  // One cell is no test.
  r = chi_square({3, 4}, {3.5, 3.5});
  EXPECT_EQ(r.p_value, 0);
  EXPECT_NE(r.message.find("too few cells"), std::string::npos) << r.message;
}

TEST(Stats, SidakCorrection) {
  EXPECT_NEAR(sidak(0.05, 1), 0.05, 1e-15);
  EXPECT_NEAR(sidak(0.01, 3), 0.003344506587403639, 1e-12);  // 1 - 0.99^(1/3)
  for (int m : {2, 10, 256})
    EXPECT_NEAR(1 - std::pow(1 - sidak(0.01, m), m), 0.01, 1e-12) << m << " tests";
}

}  // namespace
}  // namespace caustic::test
