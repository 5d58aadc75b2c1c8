// Tests of core/warp.h: inverse(sample(u)) == u, every pdf integrates to 1 over its domain,
// and a chi-square goodness of fit of sample() against pdf(). Inputs come from fixed seeds,
// so each outcome is deterministic; significance levels are stated per test.
//
// Each warp is viewed through a chart (c1, c2) of its domain in which the domain's measure is
// `jacobian * dc1 dc2`:
//   directions: (z, phi), z = cos(theta), d(omega) = dz dphi (Archimedes), 1
//   disc:       (r^2, phi),               dA = 1/2 d(r^2) dphi,             1/2
//   triangle:   ((b0 + b1)^2, b0 / (b0 + b1)), dA = 1/2 dc1 dc2,             1/2
// All three are equal-area in c1, so uniform bins in c1 have similar expected counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/warp.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPiD;
constexpr float kLargestBelowOne = 0x1.fffffep-1f;

enum class Chart { Direction, Disc, Triangle };

struct WarpCase {
  std::string name;
  Chart chart;
  std::function<Vec3(Vec2)> sample;  // disc and triangle points in x, y (z = 0)
  std::function<double(Vec3)> pdf;
  std::function<Vec2(Vec3)> inverse;
  bool azimuthal_v;  // u.y is the azimuth: periodic, and undefined at the poles
  double pdf_max;
  std::vector<double> c1_edges;  // chi-square bins in c1 (support plus empty bins around it)
  double c1_lo, c1_hi;           // normalisation domain in c1 (covers the support)
  double c2_lo, c2_hi;
  // Lines of constant c1 and of constant c2 along which the pdf jumps (quadrature bound).
  int c1_jumps, c2_jumps;
};

double jacobian(Chart chart) { return chart == Chart::Direction ? 1.0 : 0.5; }

/// The point of the domain at chart coordinates (c1, c2).
Vec3 chart_point(Chart chart, double c1, double c2) {
  switch (chart) {
    case Chart::Direction: {
      const double r = std::sqrt(std::max(0.0, 1 - c1 * c1));
      return Vec3(static_cast<float>(r * std::cos(c2)), static_cast<float>(r * std::sin(c2)),
                  static_cast<float>(c1));
    }
    case Chart::Disc: {
      const double r = std::sqrt(c1);
      return Vec3(static_cast<float>(r * std::cos(c2)), static_cast<float>(r * std::sin(c2)), 0);
    }
    case Chart::Triangle: {
      const double s = std::sqrt(c1);
      return Vec3(static_cast<float>(s * c2), static_cast<float>(s * (1 - c2)), 0);
    }
  }
  return {};
}

/// Chart coordinates of a point of the domain (the inverse of chart_point).
std::pair<double, double> chart_coords(Chart chart, Vec3 p) {
  auto azimuth = [](double x, double y) {
    const double phi = std::atan2(y, x);
    return phi < 0 ? phi + kTwoPi : phi;
  };
  switch (chart) {
    case Chart::Direction:
      return {p.z, azimuth(p.x, p.y)};
    case Chart::Disc:
      return {double(p.x) * p.x + double(p.y) * p.y, azimuth(p.x, p.y)};
    case Chart::Triangle: {
      const double s = double(p.x) + p.y;
      return {s * s, s > 0 ? p.x / s : 0.0};
    }
  }
  return {};
}

std::vector<double> uniform_edges(double lo, double hi, int n) {
  std::vector<double> e(n + 1);
  for (int i = 0; i <= n; ++i) e[i] = lo + (hi - lo) * i / n;
  return e;
}

/// Bins in c1 for a support [lo, hi] of c1 inside the chart range [range_lo, range_hi]: `n`
/// bins over the support, whose outer edges get a slack of 1e-6 against float rounding (a
/// sample may land exactly on z = 1, say), plus up to two empty bins on each side.
std::vector<double> support_edges(double lo, double hi, int n, double range_lo, double range_hi) {
  std::vector<double> e = uniform_edges(lo, hi, n);
  const double width = (hi - lo) / n;
  e.front() -= 1e-6;
  e.back() += 1e-6;
  for (int k = 1; k <= 2 && lo - k * width >= range_lo - 1e-12; ++k) {
    e.insert(e.begin(), lo - k * width);
  }
  for (int k = 1; k <= 2 && hi + k * width <= range_hi + 1e-12; ++k) e.push_back(hi + k * width);
  return e;
}

WarpCase cone_case(float cos_max) {
  return {.name = "uniform_cone(" + std::to_string(cos_max) + ")",
          .chart = Chart::Direction,
          .sample = [cos_max](Vec2 u) { return warp::uniform_cone(u, cos_max); },
          .pdf = [cos_max](Vec3 w) { return warp::uniform_cone_pdf(w, cos_max); },
          .inverse = [cos_max](Vec3 w) { return warp::uniform_cone_inverse(w, cos_max); },
          .azimuthal_v = true,
          .pdf_max = 1 / (kTwoPi * (1 - cos_max)),
          .c1_edges = support_edges(cos_max, 1, 16, -1, 1),
          .c1_lo = -1,
          .c1_hi = 1,
          .c2_lo = 0,
          .c2_hi = kTwoPi,
          .c1_jumps = 1,
          .c2_jumps = 0};
}

std::vector<WarpCase> all_cases() {
  std::vector<WarpCase> cases = {
      {.name = "cosine_hemisphere",
       .chart = Chart::Direction,
       .sample = warp::cosine_hemisphere,
       .pdf = [](Vec3 w) { return warp::cosine_hemisphere_pdf(w); },
       .inverse = warp::cosine_hemisphere_inverse,
       .azimuthal_v = false,
       .pdf_max = 1 / kPiD,
       .c1_edges = support_edges(0, 1, 16, -1, 1),
       .c1_lo = -1,
       .c1_hi = 1,
       .c2_lo = 0,
       .c2_hi = kTwoPi,
       .c1_jumps = 1,
       .c2_jumps = 0},
      {.name = "uniform_hemisphere",
       .chart = Chart::Direction,
       .sample = warp::uniform_hemisphere,
       .pdf = [](Vec3 w) { return warp::uniform_hemisphere_pdf(w); },
       .inverse = warp::uniform_hemisphere_inverse,
       .azimuthal_v = true,
       .pdf_max = 1 / kTwoPi,
       .c1_edges = support_edges(0, 1, 16, -1, 1),
       .c1_lo = -1,
       .c1_hi = 1,
       .c2_lo = 0,
       .c2_hi = kTwoPi,
       .c1_jumps = 1,
       .c2_jumps = 0},
      {.name = "uniform_sphere",
       .chart = Chart::Direction,
       .sample = warp::uniform_sphere,
       .pdf = [](Vec3 w) { return warp::uniform_sphere_pdf(w); },
       .inverse = warp::uniform_sphere_inverse,
       .azimuthal_v = true,
       .pdf_max = 1 / (2 * kTwoPi),
       .c1_edges = support_edges(-1, 1, 24, -1, 1),
       .c1_lo = -1,
       .c1_hi = 1,
       .c2_lo = 0,
       .c2_hi = kTwoPi,
       .c1_jumps = 0,
       .c2_jumps = 0},
      {.name = "concentric_disc",
       .chart = Chart::Disc,
       .sample =
           [](Vec2 u) {
             const Vec2 p = warp::concentric_disc(u);
             return Vec3(p.x, p.y, 0);
           },
       .pdf =
           [](Vec3 p) {
             return warp::concentric_disc_pdf({p.x, p.y});
           },
       .inverse =
           [](Vec3 p) {
             return warp::concentric_disc_inverse({p.x, p.y});
           },
       .azimuthal_v = false,
       .pdf_max = 1 / kPiD,
       .c1_edges = support_edges(0, 1, 16, 0, 2),
       .c1_lo = 0,
       .c1_hi = 2,
       .c2_lo = 0,
       .c2_hi = kTwoPi,
       .c1_jumps = 1,
       .c2_jumps = 0},
      {.name = "uniform_triangle",
       .chart = Chart::Triangle,
       .sample =
           [](Vec2 u) {
             const Vec2 b = warp::uniform_triangle(u);
             return Vec3(b.x, b.y, 0);
           },
       .pdf =
           [](Vec3 b) {
             return warp::uniform_triangle_pdf({b.x, b.y});
           },
       .inverse =
           [](Vec3 b) {
             return warp::uniform_triangle_inverse({b.x, b.y});
           },
       .azimuthal_v = false,
       .pdf_max = 2,
       .c1_edges = support_edges(0, 1, 16, 0, 2),
       .c1_lo = 0,
       .c1_hi = 2,
       .c2_lo = -0.5,
       .c2_hi = 1.5,  // t < 0 and t > 1 lie outside
       .c1_jumps = 1,
       .c2_jumps = 2},
  };
  for (float cos_max : {-0.5f, 0.0f, 0.5f, 0.875f, 0.99f}) cases.push_back(cone_case(cos_max));
  return cases;
}

/// Distance of two values of a periodic coordinate of period 1.
double circular_distance(double a, double b) {
  const double d = std::fabs(a - b);
  return std::min(d, 1 - d);
}

TEST(Warp, InverseUndoesSample) {
  // On a 512 x 512 grid plus the edges u = 0 and u = 1 - 2^-24 of the square, with tolerance
  // 1e-4. Seams: for azimuthal warps u.y is compared on the circle, since u.y -> 0 and u.y -> 1
  // give the same direction (the cut of atan2 at phi = 0); at a pole (x = y = 0, reached at
  // u.x = 0 for the sphere and the cones) the azimuth is undefined, so u.y is not compared
  // there. The concentric map and the triangle map are continuous bijections with continuous
  // inverses, so they are compared everywhere.
  std::vector<float> coords = {0.0f, kLargestBelowOne};
  for (int i = 0; i < 512; ++i) coords.push_back((i + 0.5f) / 512);
  for (const WarpCase& c : all_cases()) {
    int failures = 0;
    std::string first;
    for (float ux : coords) {
      for (float uy : coords) {
        const Vec3 p = c.sample({ux, uy});
        const Vec2 v = c.inverse(p);
        const bool pole = c.azimuthal_v && p.x == 0 && p.y == 0;
        const double dy = c.azimuthal_v ? circular_distance(v.y, uy) : std::fabs(v.y - uy);
        const bool inside = v.x >= 0 && v.x < 1 && v.y >= 0 && v.y < 1;
        if (inside && std::fabs(v.x - ux) <= 1e-4 && (pole || dy <= 1e-4)) continue;
        if (failures++ == 0) {
          first = "u = (" + std::to_string(ux) + ", " + std::to_string(uy) + ") -> (" +
                  std::to_string(v.x) + ", " + std::to_string(v.y) + ")";
        }
      }
    }
    EXPECT_EQ(failures, 0) << c.name << ": " << failures << " round trips off, first " << first;
  }
}

TEST(Warp, SamplesLieOnTheDomain) {
  // Directions are unit vectors and every sample has a positive density: an integrator
  // divides by it. u = 0 and u -> 1 included; the cosine hemisphere's rim (z = 0, density 0) is
  // reached only on the square's boundary and is allowed a zero pdf there.
  Pcg32 rng(11);
  for (const WarpCase& c : all_cases()) {
    int bad = 0;
    for (int i = 0; i < 100000; ++i) {
      Vec2 u = rng.next_2d();
      if (i < 4) u = {i & 1 ? kLargestBelowOne : 0.0f, i & 2 ? kLargestBelowOne : 0.0f};
      const Vec3 p = c.sample(u);
      const bool unit = c.chart != Chart::Direction || std::fabs(length(p) - 1) < 1e-5f;
      const bool rim = c.name == "cosine_hemisphere" && p.z == 0;
      if (!unit || !std::isfinite(p.x) || !(c.pdf(p) > 0 || rim)) ++bad;
    }
    EXPECT_EQ(bad, 0) << c.name;
  }
}

TEST(Warp, PdfIntegratesToOne) {
  // Midpoint rule on a fine grid of the chart over a domain that covers the support. Every pdf
  // here is linear in c1 and constant in c2 inside its support, where the midpoint rule is
  // exact, so the error comes from the row (column) of cells cut by each line along which the
  // pdf jumps: at most pdf_max * jacobian * (chart area of that row), plus rounding (1e-5).
  // Most jumps lie on cell edges, where the error is rounding only.
  for (const WarpCase& c : all_cases()) {
    const int n1 = c.chart == Chart::Triangle ? 2048 : 65536;
    const int n2 = c.chart == Chart::Triangle ? 2048 : 16;
    const double d1 = (c.c1_hi - c.c1_lo) / n1, d2 = (c.c2_hi - c.c2_lo) / n2;
    double sum = 0;
    for (int i = 0; i < n1; ++i) {
      double row = 0;
      for (int j = 0; j < n2; ++j) {
        const double c1 = c.c1_lo + (i + 0.5) * d1, c2 = c.c2_lo + (j + 0.5) * d2;
        row += c.pdf(chart_point(c.chart, c1, c2));
      }
      sum += row;
    }
    const double integral = sum * d1 * d2 * jacobian(c.chart);
    const double row = d1 * (c.c2_hi - c.c2_lo), column = d2 * (c.c1_hi - c.c1_lo);
    const double bound =
        c.pdf_max * jacobian(c.chart) * (c.c1_jumps * row + c.c2_jumps * column) + 1e-5;
    EXPECT_NEAR(integral, 1.0, bound) << c.name;
  }
}

TEST(Warp, SamplesFollowPdf) {
  // 10^6 samples per warp binned in the chart (c1 bins from the case, 32 bins in c2);
  // expected counts integrate the pdf over each bin with an 8 x 8 midpoint rule (exact for
  // these pdfs, whose jumps lie on bin edges); bins outside the support expect nothing, and a
  // sample in one fails the test. Pearson's chi-square with low-count bins pooled,
  // alpha = 0.01 with the Sidak correction over the warps.
  const std::vector<WarpCase> cases = all_cases();
  const double alpha = test::sidak(0.01, static_cast<int>(cases.size()));
  const int n_samples = 1000000, n2 = 32, sub = 8;
  Pcg32 rng(2024);
  for (const WarpCase& c : cases) {
    const std::vector<double>& e1 = c.c1_edges;
    const int n1 = static_cast<int>(e1.size()) - 1;
    // c2 bins: the azimuth over [0, 2 pi), or t over [0, 1] (slack against rounding at t = 1).
    const double c2_lo = 0, c2_hi = c.chart == Chart::Triangle ? 1.0 + 1e-6 : kTwoPi;
    std::vector<double> observed(n1 * n2, 0.0), expected(n1 * n2, 0.0);
    int outside = 0;
    for (int i = 0; i < n_samples; ++i) {
      const auto [c1, c2] = chart_coords(c.chart, c.sample(rng.next_2d()));
      const auto it = std::upper_bound(e1.begin(), e1.end(), c1);
      const int b1 = static_cast<int>(it - e1.begin()) - 1;
      const int b2 = std::min(static_cast<int>((c2 - c2_lo) / (c2_hi - c2_lo) * n2), n2 - 1);
      if (b1 < 0 || b1 >= n1 || b2 < 0) {
        ++outside;
        continue;
      }
      ++observed[b1 * n2 + b2];
    }
    for (int b1 = 0; b1 < n1; ++b1) {
      for (int b2 = 0; b2 < n2; ++b2) {
        const double w1 = (e1[b1 + 1] - e1[b1]) / sub, w2 = (c2_hi - c2_lo) / n2 / sub;
        double mass = 0;
        for (int s1 = 0; s1 < sub; ++s1) {
          for (int s2 = 0; s2 < sub; ++s2) {
            const double c1 = e1[b1] + (s1 + 0.5) * w1;
            const double c2 = c2_lo + b2 * w2 * sub + (s2 + 0.5) * w2;
            mass += c.pdf(chart_point(c.chart, c1, c2)) * w1 * w2;
          }
        }
        expected[b1 * n2 + b2] = mass * jacobian(c.chart) * n_samples;
      }
    }
    EXPECT_EQ(outside, 0) << c.name << ": samples outside the binned chart";
    const test::ChiSquareResult r = test::chi_square(observed, expected);
    EXPECT_GT(r.p_value, alpha) << c.name << ": " << r.message;
  }
}

}  // namespace
}  // namespace caustic
