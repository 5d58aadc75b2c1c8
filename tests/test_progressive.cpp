// The progressive photon-mapping rules (photon/progressive.h) against hand-computed values.
#include <gtest/gtest.h>

#include "photon/progressive.h"

namespace caustic {
namespace {

// r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1): with alpha = 2/3, passes 1..4 scale r_1^2 by
// 1, 5/6, 5/6 * 8/9 = 20/27, 20/27 * 11/12 = 55/81.
TEST(ProgressiveRadius, FollowsTheRecurrence) {
  const double a = 2.0 / 3.0;
  EXPECT_DOUBLE_EQ(progressive_radius2_scale(1, a), 1.0);
  EXPECT_NEAR(progressive_radius2_scale(2, a), 5.0 / 6.0, 1e-13);
  EXPECT_NEAR(progressive_radius2_scale(3, a), 20.0 / 27.0, 1e-13);
  EXPECT_NEAR(progressive_radius2_scale(4, a), 55.0 / 81.0, 1e-13);
  // The closed form equals the recurrence far out, and decays as i^(alpha - 1).
  double r2 = 1;
  for (uint64_t i = 1; i < 100000; ++i) r2 *= (i + a) / (i + 1);
  EXPECT_NEAR(progressive_radius2_scale(100000, a), r2, 1e-9 * r2);
  EXPECT_NEAR(progressive_radius2_scale(100000, a) * std::tgamma(1 + a) / std::pow(1e5, a - 1), 1.0,
              1e-4);
}

TEST(ProgressiveRadius, AlphaOneKeepsTheRadius) {
  for (uint64_t i : {1u, 2u, 10u, 1000000u}) EXPECT_EQ(progressive_radius2_scale(i, 1.0), 1.0);
}

TEST(ProgressiveRadius, AlphaIsValidated) {
  for (double bad : {0.0, -0.5, 1.0001, std::nan("")})
    EXPECT_THROW(validate_alpha(bad), std::invalid_argument) << bad;
  EXPECT_NO_THROW(validate_alpha(1.0));
  EXPECT_NO_THROW(validate_alpha(1e-6));
}

// SPPM's update: N' = N + alpha M, R'^2 = R^2 N' / (N + M), tau' = (tau + flux) R'^2 / R^2.
TEST(ProgressiveStats, UpdateByHand) {
  ProgressiveStats s;
  s.r2 = 4;
  const double flux1[3] = {3, 6, 9};
  progressive_update(s, 3, flux1, 0.5);  // N' = 1.5, ratio 0.5
  EXPECT_DOUBLE_EQ(s.n, 1.5);
  EXPECT_DOUBLE_EQ(s.r2, 2);
  EXPECT_DOUBLE_EQ(s.tau[0], 1.5);
  EXPECT_DOUBLE_EQ(s.tau[2], 4.5);
  const double flux2[3] = {0.5, 0, 0};
  progressive_update(s, 2, flux2, 0.5);  // N' = 2.5, ratio 2.5 / 3.5
  EXPECT_DOUBLE_EQ(s.n, 2.5);
  EXPECT_DOUBLE_EQ(s.r2, 2 * 2.5 / 3.5);
  EXPECT_DOUBLE_EQ(s.tau[0], 2.0 * 2.5 / 3.5);
  const double none[3] = {1, 1, 1};
  progressive_update(s, 0, none, 0.5);  // no photon: nothing changes
  EXPECT_DOUBLE_EQ(s.n, 2.5);
  // alpha = 1: the radius stays, tau accumulates.
  ProgressiveStats f;
  f.r2 = 1;
  progressive_update(f, 7, flux1, 1.0);
  EXPECT_DOUBLE_EQ(f.r2, 1);
  EXPECT_DOUBLE_EQ(f.tau[1], 6);
}

}  // namespace
}  // namespace caustic
