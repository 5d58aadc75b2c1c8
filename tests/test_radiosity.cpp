// Radiosity (radiosity/): the point-to-polygon form factor against Monte Carlo, area form
// factors of parallel and perpendicular squares against their closed forms as the texels
// shrink, reciprocity, energy balance in a closed box, the closed room's 1 / (1 - a) at every
// patch, the three solvers' agreement, the residual and unshot-energy history, hierarchical
// link counts, and rendering against the path tracer.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"
#include "core/rng.h"
#include "core/warp.h"
#include "passes/pass.h"
#include "radiosity/elements.h"
#include "radiosity/form_factor.h"
#include "radiosity/links.h"
#include "radiosity/radiosity.h"
#include "radiosity/solver.h"
#include "render_util.h"
#include "scene_builder.h"
#include "scenes/loader.h"
#include "stats.h"

namespace caustic {
namespace {

using namespace radiosity;

// ---- closed forms (Howell's catalogue of configuration factors)

/// Form factor between two parallel, directly opposed rectangles a x b at distance c.
double parallel_rectangles(double a, double b, double c) {
  const double x = a / c, y = b / c;
  const double s = std::log(std::sqrt((1 + x * x) * (1 + y * y) / (1 + x * x + y * y))) +
                   x * std::sqrt(1 + y * y) * std::atan(x / std::sqrt(1 + y * y)) +
                   y * std::sqrt(1 + x * x) * std::atan(y / std::sqrt(1 + x * x)) -
                   x * std::atan(x) - y * std::atan(y);
  return 2 / (M_PI * x * y) * s;
}

/// From rectangle 1 (w x l) to rectangle 2 (h x l) sharing the edge of length l, at 90 degrees.
double perpendicular_rectangles(double w, double h, double l) {
  const double W = w / l, H = h / l, W2 = W * W, H2 = H * H, R = std::sqrt(W2 + H2);
  const double a = (1 + W2) * (1 + H2) / (1 + W2 + H2);
  const double b = std::pow(W2 * (1 + W2 + H2) / ((1 + W2) * (W2 + H2)), W2);
  const double c = std::pow(H2 * (1 + W2 + H2) / ((1 + H2) * (W2 + H2)), H2);
  return (W * std::atan(1 / W) + H * std::atan(1 / H) - R * std::atan(1 / R) +
          0.25 * std::log(a * b * c)) /
         (M_PI * W);
}

/// From a differential area to a parallel rectangle a x b at distance c, one corner of the
/// rectangle straight above the area.
double point_to_parallel_rectangle(double a, double b, double c) {
  const double A = a / c, B = b / c, sa = std::sqrt(1 + A * A), sb = std::sqrt(1 + B * B);
  return (A / sa * std::atan(B / sa) + B / sb * std::atan(A / sb)) / (2 * M_PI);
}

// ---- scenes

struct Built {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Lightmaps> maps;
  std::unique_ptr<Elements> e;
};

Built build(SceneData d, float texels_per_meter, int points = 1) {
  Built b;
  b.scene = std::make_unique<Scene>(std::move(d));
  LightmapOptions lo;
  lo.atlas.texels_per_meter = texels_per_meter;
  b.maps = std::make_unique<Lightmaps>(b.scene->data(), lo);
  b.e = std::make_unique<Elements>(*b.scene, *b.maps, points);
  return b;
}

/// Rectangle A (1 x 1 on the floor, facing up) and B: parallel, facing down, `gap` above; or
/// perpendicular, `h` high, standing on A's back edge and facing +z. Meshes 0 and 1.
SceneData two_rectangles(bool perpendicular, float h = 1, float gap = 1) {
  SceneData d;
  d.materials.push_back(test::lambert(Color(0.5f)));
  test::add_quad(d, {0, 0, 0}, {0, 0, 1}, {1, 0, 0}, 0);
  if (perpendicular)
    test::add_quad(d, {0, 0, 0}, {1, 0, 0}, {0, h, 0}, 0);
  else
    test::add_quad(d, {0, gap, 0}, {1, 0, 0}, {0, 0, 1}, 0);
  d.triangles[2].mesh = d.triangles[3].mesh = 1;
  d.meshes = {{"a"}, {"b"}};
  return d;
}

/// The area-weighted form factors F_AB, F_BA between meshes 0 and 1 from a set of links (any
/// level: each link's f is a mean over its receiver).
std::pair<double, double> mesh_form_factors(const Elements& e, const std::vector<Link>& links) {
  double ga = 0, gb = 0, area_a = 0, area_b = 0;
  for (const Link& l : links) {
    const Cell& p = e.cells()[cell_of(l.p)];
    const Cell& q = e.cells()[cell_of(l.q)];
    if (p.mesh == q.mesh) continue;
    const bool pa = p.mesh == 0;
    ga += (pa ? p : q).area * (pa ? l.f_pq : l.f_qp);
    gb += (pa ? q : p).area * (pa ? l.f_qp : l.f_pq);
  }
  for (const Cell& c : e.cells())
    if (c.leaf()) (c.mesh == 0 ? area_a : area_b) += c.area;
  return {ga / area_a, gb / area_b};
}

/// A closed cube room of side 1 m, every face Lambertian of albedo `albedo` facing inward, one
/// mesh per face; every face emits `emission` (the furnace) or only the ceiling does. With
/// `occluder`, a floating cube of side 0.3 m in the middle, faces outward: one mesh (its six
/// charts clustered) or six.
SceneData closed_room(float albedo, Color emission, bool furnace, bool occluder = false,
                      bool occluder_one_mesh = true) {
  SceneData d;
  d.materials.push_back(test::lambert(Color(albedo)));
  d.materials.push_back(test::lambert(Color(albedo), emission));
  const Vec3 o(0, 0, 0), x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  struct F {
    Vec3 p, a, b;
  };
  const F faces[6] = {{o, z, x}, {y, x, z}, {o, x, y},
                      {z, y, x}, {o, y, z}, {x, z, y}};  // floor, ceiling, walls
  for (int f = 0; f < 6; ++f) {
    const uint32_t first = uint32_t(d.triangles.size());
    test::add_quad(d, faces[f].p, faces[f].a, faces[f].b, furnace || f == 1 ? 1 : 0);
    for (size_t t = first; t < d.triangles.size(); ++t) d.triangles[t].mesh = uint32_t(f);
    d.meshes.push_back({"face" + std::to_string(f)});
  }
  if (occluder) {
    const Vec3 c(0.35f, 0.35f, 0.35f);
    const float h = 0.3f;
    const F box[6] = {{c, x * h, z * h}, {c + y * h, z * h, x * h},
                      {c, y * h, x * h}, {c + z * h, x * h, y * h},
                      {c, z * h, y * h}, {c + x * h, y * h, z * h}};
    for (int f = 0; f < 6; ++f) {
      const uint32_t first = uint32_t(d.triangles.size());
      test::add_quad(d, box[f].p, box[f].a, box[f].b, 0);
      for (size_t t = first; t < d.triangles.size(); ++t)
        d.triangles[t].mesh = occluder_one_mesh ? 6 : uint32_t(6 + f);
      if (!occluder_one_mesh || f == 0) d.meshes.push_back({"box" + std::to_string(f)});
    }
  }
  d.cameras.push_back(test::camera_at({0.5f, 0.5f, 0.95f}, {0.5f, 0.45f, 0}, 1.2f));
  return d;
}

struct Solved {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Lightmaps> maps;
  RadiosityReport report;
};

Solved solve(SceneData d, RadiosityOptions o) {
  Solved s;
  s.scene = std::make_unique<Scene>(std::move(d));
  s.maps = std::make_unique<Lightmaps>(s.scene->data(), o.lightmap);
  s.report = solve_radiosity(*s.scene, *s.maps, o, true);
  return s;
}

/// The full irradiance of every chart-covered texel's front side, in grid order.
std::vector<Color> front_texels(const Lightmaps& maps) {
  std::vector<Color> v;
  for (const LightmapGrid& g : maps.grids())
    for (size_t t = 0; t < g.area.size(); ++t)
      if (g.state[t] == texel_state::kValid) v.push_back(g.value[0][t]);
  return v;
}

// ---- form factors

// Lambert's contour integral from a point against a Monte Carlo estimate of the same projected
// solid angle: the fraction of 200k cosine-distributed directions that hit the polygon is
// binomial with mean F, and each configuration passes a two-sided z-test at alpha = 1e-3
// (Sidak over the 8 configurations: family rate 0.8 %). Configurations cover a polygon wholly
// above the horizon, one cut by it (clipping), one wholly below (exactly 0), a triangle and a
// tilted pentagon.
TEST(FormFactor, PointToPolygonMatchesMonteCarlo) {
  // A convex pentagon in the tilted plane through (0, 1, 0) spanned by e1 and e2.
  auto tilted_pentagon = [] {
    const Vec3 o(0, 1, 0), e1 = normalize(Vec3(1, 0.2f, 0)), e2 = normalize(Vec3(0, 0.3f, 1));
    std::vector<Vec3> v;
    for (auto [u, w] :
         {std::pair{0.0f, 0.0f}, {1.0f, 0.1f}, {1.4f, 0.9f}, {0.6f, 1.5f}, {-0.3f, 0.8f}})
      v.push_back(o + e1 * u + e2 * w);
    return v;
  };
  struct Config {
    Vec3 x, n;
    std::vector<Vec3> poly;
  };
  const std::vector<Vec3> square = {{-1, 1, -1}, {1, 1, -1}, {1, 1, 1}, {-1, 1, 1}};
  const std::vector<Config> configs = {
      {{0, 0, 0}, {0, 1, 0}, square},
      {{0.3f, 0, 0.2f}, {0, 1, 0}, square},
      {{0, 0, 0}, normalize(Vec3(1, 1, 0)), square},
      {{0, 0, 0}, normalize(Vec3(1, 0.2f, 0)), square},  // mostly below the horizon: clipped
      {{0, 0, 0}, {0, -1, 0}, square},                   // behind: 0
      {{0, 0, 0}, {0, 1, 0}, {{0, 2, 0}, {1, 2, 0}, {0, 2, 1}}},
      {{0, 0, 0}, normalize(Vec3(0.2f, 1, 0.1f)), tilted_pentagon()},
      {{0, 0, 0}, {0, 0, 1}, {{-5, -5, 0.01f}, {5, -5, 0.01f}, {5, 5, 0.01f}, {-5, 5, 0.01f}}},
  };
  const double alpha = test::sidak(0.01, int(configs.size()));
  const int n = 200000;
  Pcg32 rng(17);
  for (size_t c = 0; c < configs.size(); ++c) {
    const Config& k = configs[c];
    const double f = polygon_form_factor(k.x, k.n, k.poly);
    // The polygon's plane and its inside test (it is convex and planar).
    const Vec3 pn = normalize(cross(k.poly[1] - k.poly[0], k.poly[2] - k.poly[0]));
    const Frame frame(k.n);
    int hits = 0;
    for (int i = 0; i < n; ++i) {
      const Vec3 w = frame.to_world(warp::cosine_hemisphere({rng.next_float(), rng.next_float()}));
      const float denom = dot(w, pn);
      if (std::fabs(denom) < 1e-9f) continue;
      const float t = dot(k.poly[0] - k.x, pn) / denom;
      if (!(t > 0)) continue;
      const Vec3 p = k.x + w * t;
      bool in = true;
      for (size_t j = 0; j < k.poly.size() && in; ++j)
        in = dot(cross(k.poly[(j + 1) % k.poly.size()] - k.poly[j], p - k.poly[j]), pn) >= 0;
      hits += in;
    }
    const double est = double(hits) / n;
    std::printf("config %zu: contour %.6f, Monte Carlo %.6f\n", c, f, est);
    if (f == 0) {
      EXPECT_EQ(hits, 0) << c;
      continue;
    }
    const double z = (est - f) / std::sqrt(f * (1 - f) / n);
    EXPECT_GT(test::z_two_sided_p(z), alpha) << "config " << c << ": z = " << z;
  }
  // And against the closed form of a rectangle with a corner above the point: the two are
  // exact formulas, so they agree up to the rounding of the float corners (bound 1e-6
  // relative).
  for (auto [a, b, h] : {std::tuple{1.0, 1.0, 1.0}, {2.0, 0.5, 0.3}, {0.1, 3.0, 2.0}}) {
    const std::vector<Vec3> rect = {{0, 0, float(h)},
                                    {float(a), 0, float(h)},
                                    {float(a), float(b), float(h)},
                                    {0, float(b), float(h)}};
    const double f = polygon_form_factor({0, 0, 0}, {0, 0, 1}, rect);
    EXPECT_NEAR(f, point_to_parallel_rectangle(a, b, h), 1e-6 * f) << a << " " << b << " " << h;
  }
}

// From a point inside a closed cube the six faces tile the hemisphere: the form factors sum to
// 1 wherever the point is and however it faces, up to rounding: the corners, the point and
// its normal are floats (a unit normal's length is only float-accurate, ~6e-8), so the bound
// is 1e-6 (measured at most 4e-8).
TEST(FormFactor, ClosedCubeTilesTheHemisphere) {
  Built b = build(closed_room(0.5f, Color(), false), 1);
  Pcg32 rng(5);
  for (int i = 0; i < 50; ++i) {
    const Vec3 x(0.05f + 0.9f * rng.next_float(), 0.05f + 0.9f * rng.next_float(),
                 0.05f + 0.9f * rng.next_float());
    const Vec3 n = warp::uniform_sphere({rng.next_float(), rng.next_float()});
    double sum = 0;
    for (uint32_t r : b.e->roots()) sum += node_form_factor(*b.e, x, n, node_of(r, 0));
    EXPECT_NEAR(sum, 1.0, 1e-6) << i;
  }
}

// Area form factors of parallel and perpendicular unit squares (and of a 1 x 0.5 rectangle on
// a unit square's edge) from the full matrix of texel links against the closed forms. The
// point-to-patch rule integrates each receiver at one point per texel, so the error is a
// discretisation error that must fall as the texels shrink: measured F_AB errors of 2e-3,
// 5e-4, 1.2e-4 (parallel) and 5e-4, 1.2e-4, 3e-5 (perpendicular) at 4, 8, 16 texels per metre,
// O(h^2). The test asks for a fall of at least 3x per halving and, at 16 texels per metre, a
// relative error under 1e-3. Reciprocity A_A F_AB = A_B F_BA is checked on the unequal
// rectangles, to the same 1e-3.
TEST(FormFactor, SquaresMatchClosedFormsAsTexelsShrink) {
  struct Case {
    bool perpendicular;
    float h;
    double exact_ab;
  };
  const Case cases[] = {{false, 1, parallel_rectangles(1, 1, 1)},
                        {true, 1, perpendicular_rectangles(1, 1, 1)},
                        {true, 0.5f, perpendicular_rectangles(1, 0.5, 1)}};
  for (const Case& c : cases) {
    std::vector<double> errors;
    for (float tpm : {4.0f, 8.0f, 16.0f}) {
      Built b = build(two_rectangles(c.perpendicular, c.h), tpm);
      LinkCounts counts;
      const auto [fab, fba] = mesh_form_factors(*b.e, full_matrix_links(*b.scene, *b.e, counts));
      errors.push_back(std::fabs(fab / c.exact_ab - 1));
      std::printf(
          "%s h %.1f, %g texels/m (%zu patches): F_AB %.6f (exact %.6f), F_BA %.6f "
          "(exact %.6f)\n",
          c.perpendicular ? "perpendicular" : "parallel", c.h, tpm, b.e->leaves(), fab, c.exact_ab,
          fba, c.exact_ab / c.h);
      if (tpm == 16) {
        EXPECT_LT(errors.back(), 1e-3);
        EXPECT_NEAR(fba * c.h, fab, 1e-3 * fab) << "reciprocity";
        EXPECT_NEAR(fba / (c.exact_ab / c.h), 1.0, 1e-3);
      }
    }
    EXPECT_LT(errors[1], errors[0] / 3);
    EXPECT_LT(errors[2], errors[1] / 3);
  }
}

// Reciprocity link by link, A_p f_pq = A_q f_qp, in the closed room with a floating occluder
// (visibility by rays): each link's two form factors are estimated independently (at p's
// quadrature points and at q's), so they differ by the quadrature error, which must fall as
// the quadrature gets finer (1, 2, 3 points per texel side; measured 3.9 %, 1.0 %, 0.5 % mean
// relative difference, area-weighted, over the full matrix's links). Summed over all links
// the two sides agree to 2e-3 at every quadrature (measured 9.7e-4, 2e-5, 1e-5).
TEST(FormFactor, ReciprocityOverEveryLink) {
  std::vector<double> errors;
  for (int points : {1, 2, 3}) {
    Built b = build(closed_room(0.5f, Color(), false, true), 8, points);
    LinkCounts counts;
    const std::vector<Link> links = full_matrix_links(*b.scene, *b.e, counts);
    double diff = 0, total = 0, sum_pq = 0, sum_qp = 0;
    for (const Link& l : links) {
      const double ap = b.e->cells()[cell_of(l.p)].area, aq = b.e->cells()[cell_of(l.q)].area;
      const double x = ap * l.f_pq, y = aq * l.f_qp;
      diff += std::fabs(x - y);
      total += 0.5 * (x + y);
      sum_pq += x;
      sum_qp += y;
    }
    errors.push_back(diff / total);
    std::printf(
        "%d points per side, %zu links: mean |A_p f_pq - A_q f_qp| / mean = %.4f; sums "
        "%.6f %.6f\n",
        points, links.size(), diff / total, sum_pq, sum_qp);
    EXPECT_NEAR(sum_pq / sum_qp, 1.0, 2e-3);
  }
  EXPECT_LT(errors[1], errors[0]);
  EXPECT_LT(errors[2], errors[1]);
  EXPECT_LT(errors[2], 0.01);
}

// ---- the system and its solvers

/// Links of `e`: the full matrix, or hierarchical ones refined by the BF oracle against the
/// emission alone (one pass, as solve_radiosity's first).
std::vector<Link> make_links(const Scene& scene, const Elements& e, bool hierarchical,
                             double refine = 1e-4) {
  LinkCounts counts;
  if (!hierarchical) return full_matrix_links(scene, e, counts);
  const System seed(e, {});
  const std::vector<double> b = seed.brightness();
  std::vector<uint8_t> lit;
  for (uint32_t r : e.roots())
    for (uint32_t s = 0; s < 2; ++s) lit.push_back(b[node_of(r, s)] > 0);
  // Every root counts as lit, so that every pair is linked (the oracle still weighs by B).
  std::fill(lit.begin(), lit.end(), 1);
  const Oracle oracle{refine * seed.emitted_power(), &b};
  return link_lit_roots(scene, e, oracle, std::vector<uint8_t>(lit.size(), 0), lit, counts);
}

/// The true residual of a solution: sum over leaves of A |E + rho H(B - U) - B| (the gathering
/// solvers have U = 0; shooting's B - U is what it has shot), and the largest reflectance.
double true_residual(const System& sys) {
  double r = 0;
  for (uint32_t c : sys.leaf_cells())
    for (uint32_t side = 0; side < 2; ++side) {
      const uint32_t n = node_of(c, side);
      const Color d =
          sys.emission(n) + sys.reflectance(n) * sys.gather(n).full - sys.radiosity()[n];
      r += sys.area(n) * channel_mean(vabs(d));
    }
  return r;
}

/// The norm of the iteration operator K (B = E + K B on the leaves) in the area-weighted L1
/// norm: its largest column sum, sum_l A_l rho_l |dH_l / dB_m| / A_m over leaves l, for each
/// leaf m (a link from an internal source shines with the area-weighted mean of its leaves).
double operator_norm(const System& sys) {
  const Elements& e = sys.elements();
  std::vector<double> by_source(sys.nodes(), 0.0);
  for (uint32_t c : sys.leaf_cells())
    for (uint32_t side = 0; side < 2; ++side) {
      const uint32_t l = node_of(c, side);
      const double w = sys.area(l) * max_component(sys.reflectance(l));
      for (int32_t x = int32_t(c); x >= 0; x = e.cells()[size_t(x)].parent) {
        const uint32_t a = node_of(uint32_t(x), side);
        for (const System::Entry& en : sys.entries(a))
          by_source[en.node] += w * std::fabs(sys.factor(en, a, l)) / sys.area(en.node);
      }
    }
  double norm = 0;
  for (uint32_t c : sys.leaf_cells())
    for (uint32_t side = 0; side < 2; ++side) {
      double col = 0;
      for (int32_t x = int32_t(c); x >= 0; x = e.cells()[size_t(x)].parent)
        col += by_source[node_of(uint32_t(x), side)];
      norm = std::max(norm, col);
    }
  return norm;
}

double leaf_l1(const System& a, const System& b) {
  double d = 0;
  for (uint32_t c : a.leaf_cells())
    for (uint32_t side = 0; side < 2; ++side) {
      const uint32_t n = node_of(c, side);
      d += a.area(n) * channel_mean(vabs(a.radiosity()[n] - b.radiosity()[n]));
    }
  return d;
}

// Jacobi, Gauss-Seidel and Southwell shooting on the same links (the full matrix; hierarchical
// with the floating occluder as six meshes, and as one whose six charts are clustered; the
// room lit from the ceiling, albedo 0.7) converge to one solution.
// The bound is the residual's: for B = E + K B with ||K|| < 1 in the area-weighted L1 norm
// (computed from the links: about the albedo, as the form factors nearly tile each
// hemisphere), any B' has ||B' - B|| <= ||r(B')|| / (1 - ||K||), so two solutions differ by at
// most the sum of their true residuals (computed here from the links, not taken from the
// solver) over 1 - ||K||. A cluster shines with the mean of faces that see different things,
// so its columns can sum over 1 in this norm (1.08 here) although the iteration contracts:
// there the bound uses the rate Jacobi converges at (its spectral radius, asymptotically). Each
// solver's reported final residual must be within its tolerance, and the true one within a
// factor 2 of it.
TEST(RadiositySolver, ThreeSolversAgree) {
  struct Case {
    bool hierarchical, one_mesh;
    const char* name;
  };
  for (const Case& c : {Case{false, true, "full matrix"}, Case{true, false, "hierarchical"},
                        Case{true, true, "hierarchical, clustered occluder"}}) {
    Built b = build(closed_room(0.7f, Color(1.0f), false, true, c.one_mesh), 8);
    const std::vector<Link> links = make_links(*b.scene, *b.e, c.hierarchical);
    std::vector<std::unique_ptr<System>> systems;
    std::vector<double> residuals;
    double rate = 0;  // Jacobi's largest residual ratio over its last five iterations
    for (SolverKind k : {SolverKind::Jacobi, SolverKind::GaussSeidel, SolverKind::Shooting}) {
      systems.push_back(std::make_unique<System>(*b.e, links, std::vector<std::array<Color, 2>>{},
                                                 0.0f, b.scene.get()));
      SolveOptions so;
      so.solver = k;
      so.tolerance = 1e-6;
      so.max_iterations = 100000;
      so.quiet = true;
      const std::vector<Iteration> h = systems.back()->solve(so);
      ASSERT_GE(h.size(), 6u);
      EXPECT_LE(h.back().residual, so.tolerance) << solver_name(k);
      if (k == SolverKind::Jacobi)
        for (size_t i = h.size() - 5; i < h.size(); ++i)
          rate = std::max(rate, h[i].residual / h[i - 1].residual);
      const double phi = systems.back()->emitted_power();
      residuals.push_back(true_residual(*systems.back()));
      std::printf("%s %s: %u iterations, reported residual %.2e, true %.2e\n", c.name,
                  std::string(solver_name(k)).c_str(), h.back().iteration, h.back().residual,
                  residuals.back() / phi);
      EXPECT_LE(residuals.back() / phi, 2 * so.tolerance) << solver_name(k);
    }
    // The contraction: ||K||, or where clusters shine with the mean of faces that see
    // different things (their columns can sum over 1 in this norm), Jacobi's observed rate
    // (the spectral radius it converges at: the asymptotic bound).
    const double norm = operator_norm(*systems[0]);
    const double contraction = norm < 1 ? norm : rate;
    std::printf("  ||K|| = %.4f, Jacobi's rate %.4f\n", norm, rate);
    if (!c.one_mesh || !c.hierarchical) {
      EXPECT_LT(norm, 1.0) << "no clusters here";
    }
    ASSERT_LT(contraction, 1.0);
    for (size_t i = 0; i < 3; ++i)
      for (size_t j = i + 1; j < 3; ++j) {
        const double d = leaf_l1(*systems[i], *systems[j]);
        const double bound = (residuals[i] + residuals[j]) / (1 - contraction);
        std::printf("  solvers %zu and %zu differ by %.3e W (bound %.3e W)\n", i, j, d, bound);
        EXPECT_LE(d, bound) << i << " " << j;
      }
  }
}

// Each iteration reports its residual and unshot energy: the residual (unshot power over
// emitted power) falls below the tolerance, the unshot energy is the residual times the
// emitted power, and the iteration counter and clock advance. Jacobi's residual falls at
// least geometrically with the room's albedo (0.5 here): each step multiplies the error by the
// iteration matrix, of norm at most rho_max (x 1.05 for reciprocity); shooting's residual is
// the unshot power left, which can only fall.
TEST(RadiositySolver, HistoryReportsResidualAndUnshotEnergy) {
  Built b = build(closed_room(0.5f, Color(1.0f), false, true), 8);
  const std::vector<Link> links = make_links(*b.scene, *b.e, false);
  for (SolverKind k : {SolverKind::Jacobi, SolverKind::GaussSeidel, SolverKind::Shooting}) {
    System sys(*b.e, links, {}, 0.0f, b.scene.get());
    SolveOptions so;
    so.solver = k;
    so.tolerance = 1e-6;
    so.quiet = true;
    const std::vector<Iteration> h = sys.solve(so);
    ASSERT_GE(h.size(), 3u) << solver_name(k);
    for (size_t i = 0; i < h.size(); ++i) {
      EXPECT_EQ(h[i].iteration, i + 1);
      EXPECT_NEAR(h[i].unshot, h[i].residual * sys.emitted_power(), 1e-9 * h[i].unshot + 1e-15);
      if (i > 0) {
        EXPECT_GE(h[i].seconds, h[i - 1].seconds);
      }
      if (i > 0 && k == SolverKind::Jacobi) {
        EXPECT_LE(h[i].residual, 0.5 * 1.05 * h[i - 1].residual);
      }
      if (i > 0 && k == SolverKind::Shooting) {
        EXPECT_LE(h[i].residual, h[i - 1].residual);
      }
    }
    EXPECT_LE(h.back().residual, so.tolerance);
    EXPECT_GT(h[h.size() - 2].residual, so.tolerance);  // it stopped at the first below
    // The iteration budget stops it too, and says so by a residual above the tolerance.
    System capped(*b.e, links, {}, 0.0f, b.scene.get());
    so.max_iterations = 2;
    const std::vector<Iteration> c = capped.solve(so);
    EXPECT_EQ(c.size(), 2u);
    EXPECT_GT(c.back().residual, so.tolerance);
  }
}

// ---- whole solutions (solve_radiosity)

// Energy balance in closed boxes (the empty room lit from the ceiling, and with a floating
// occluder), at the default settings: the power the patches emit equals what they absorb plus
// what leaves them toward no patch, within 1e-3 of the emitted power, for the full matrix and
// hierarchical links at two texel densities. The balance holds exactly for reciprocal form
// factors at convergence; what remains is the quadrature's reciprocity error and, for
// hierarchical links, the sources that shine with the mean radiosity of their leaves
// (measured: full matrix 5e-7 and 7.7e-4, hierarchical up to 9.6e-4 with the occluder at 16
// texels/m). The box is closed, so the escaped part is small too: under 2 % (the form
// factors' shortfall from 1 where rays decide visibility; exactly 0 in the empty room).
TEST(Radiosity, EnergyBalanceInAClosedBox) {
  for (bool occluder : {false, true})
    for (bool hierarchical : {false, true})
      for (float tpm : {8.0f, 16.0f}) {
        if (!hierarchical && tpm > 8) continue;  // the full matrix grows as n^2
        RadiosityOptions o;
        o.hierarchical = hierarchical;
        o.lightmap.atlas.texels_per_meter = tpm;
        o.tolerance = 1e-6;
        const Solved s = solve(closed_room(0.5f, Color(1.0f), false, occluder), o);
        const RadiosityReport& r = s.report;
        const double imbalance = (r.emitted - r.absorbed - r.escaped) / r.emitted;
        std::printf(
            "%s, %s, %g texels/m: emitted %.5f W, absorbed %.5f W, escaped %.5f W: "
            "imbalance %.2e\n",
            occluder ? "occluder" : "empty", hierarchical ? "hierarchical" : "full matrix", tpm,
            r.emitted, r.absorbed, r.escaped, imbalance);
        EXPECT_NEAR(r.emitted, kPi, 1e-4);
        EXPECT_LT(std::fabs(imbalance), 1e-3);
        EXPECT_LT(std::fabs(r.escaped), 0.02 * r.emitted);
      }
}

// The furnace: a closed room whose every face emits E = pi (radiance 1) with albedo a has
// B = E / (1 - a) everywhere, so every texel's irradiance is pi / (1 - a). Both the full
// matrix and hierarchical links reach it at every patch to 1e-5: the links of a leaf and of
// its ancestors tile the hemisphere of its point exactly, so only the tolerance 1e-7 and
// float rounding remain (measured at most 1.3e-6).
TEST(Radiosity, FurnaceRoomReachesOneOverOneMinusAlbedo) {
  for (float albedo : {0.5f, 0.9f})
    for (bool hierarchical : {false, true}) {
      RadiosityOptions o;
      o.hierarchical = hierarchical;
      o.lightmap.atlas.texels_per_meter = 8;
      o.tolerance = 1e-7;
      o.max_iterations = 100000;
      const Solved s = solve(closed_room(albedo, Color(1.0f), true), o);
      const double exact = kPi / (1 - albedo);
      double worst = 0, mean = 0;
      const std::vector<Color> texels = front_texels(*s.maps);
      for (const Color& c : texels) {
        worst = std::max(worst, std::fabs(c.y / exact - 1));
        mean += c.y / texels.size();
      }
      std::printf("furnace a = %.1f, %s: worst texel error %.2e, mean %.6f (exact %.6f)\n", albedo,
                  hierarchical ? "hierarchical" : "full matrix", worst, mean, exact);
      EXPECT_LT(worst, 1e-5);
      EXPECT_NEAR(mean / exact, 1.0, 1e-5);
    }
}

// The solvers agree through solve_radiosity too, texel by texel (tolerance 1e-6). With the
// full matrix the links are the same for all three, so the texels agree to about the
// tolerance: bound 1e-5 for the worst texel (measured 1.3e-6). Hierarchical refinement
// re-links after each pass with that pass's radiosity, which differs between solvers within
// the loose intermediate tolerance (1e-2), so the link sets may differ: bound 1e-3 for the
// worst texel (measured 1.2e-4).
TEST(Radiosity, SolversAgreeTexelByTexel) {
  for (bool hierarchical : {false, true}) {
    std::vector<std::vector<Color>> runs;
    for (SolverKind k : {SolverKind::Jacobi, SolverKind::GaussSeidel, SolverKind::Shooting}) {
      RadiosityOptions o;
      o.solver = k;
      o.hierarchical = hierarchical;
      o.lightmap.atlas.texels_per_meter = 8;
      o.tolerance = 1e-6;
      runs.push_back(front_texels(*solve(closed_room(0.5f, Color(1.0f), false, true), o).maps));
    }
    for (size_t i = 1; i < runs.size(); ++i) {
      ASSERT_EQ(runs[i].size(), runs[0].size());
      double worst = 0, diff = 0, sum = 0;
      for (size_t t = 0; t < runs[0].size(); ++t) {
        const double a = luminance(runs[0][t]), b = luminance(runs[i][t]);
        worst = std::max(worst, std::fabs(a - b) / std::max(a, 1e-6));
        diff += std::fabs(a - b);
        sum += a;
      }
      std::printf("%s: jacobi vs %s: worst texel %.2e, mean %.2e\n",
                  hierarchical ? "hierarchical" : "full matrix",
                  i == 1 ? "gauss-seidel" : "shooting", worst, diff / sum);
      EXPECT_LT(worst, hierarchical ? 1e-3 : 1e-5);
    }
  }
}

// Hierarchical links against the patch count on cornell-diffuse as the texel density rises
// (1024, 4096, 16384 texels): the full matrix would link n^2 / 2 pairs of leaf nodes (both
// sides of n patches), while the BF oracle stops refining where a link carries less than its
// share of the emitted power, so the links stop growing once the patches are smaller than
// that: the fitted exponent of links against patches must be under 1 (measured 0.36 over the
// three densities, 0.05 over the last two), and at 16384 texels the links must be under 1e-3
// of the leaf pairs (measured 22458 links for 9757 patches: 1.2e-4 of 1.9e8 pairs).
TEST(Radiosity, HierarchicalLinksGrowSlowerThanPatches) {
  Scene scene(load_gltf(test::scene_path("cornell-diffuse")));
  std::vector<double> lp, ll;
  for (uint64_t texels : {1024u, 4096u, 16384u}) {
    RadiosityOptions o;
    o.lightmap.atlas.texel_budget = texels;
    Lightmaps maps(scene.data(), o.lightmap);
    const RadiosityReport r = solve_radiosity(scene, maps, o, true);
    const double pairs = 0.5 * (2.0 * r.leaves) * (2.0 * r.leaves);
    std::printf(
        "%llu texels: %llu patches, %llu links (%.2e of the %.2e leaf pairs), %llu "
        "per-leaf form factors\n",
        static_cast<unsigned long long>(texels), static_cast<unsigned long long>(r.leaves),
        static_cast<unsigned long long>(r.links), r.links / pairs, pairs,
        static_cast<unsigned long long>(r.leaf_factors));
    lp.push_back(std::log(double(r.leaves)));
    ll.push_back(std::log(double(r.links)));
    if (texels == 16384) {
      EXPECT_LT(r.links, 1e-3 * pairs);
    }
  }
  const double mx = (lp[0] + lp[1] + lp[2]) / 3, my = (ll[0] + ll[1] + ll[2]) / 3;
  double sxy = 0, sxx = 0;
  for (int i = 0; i < 3; ++i)
    sxy += (lp[i] - mx) * (ll[i] - my), sxx += (lp[i] - mx) * (lp[i] - mx);
  std::printf("fitted exponent of links against patches: %.3f\n", sxy / sxx);
  EXPECT_LT(sxy / sxx, 1.0);
}

// ---- rendering

/// Bias² of `img` against `ref` with its standard error, from the per-pixel terms
/// [(x - y)^2 - v_x - v_y] / (y^2 + 0.01) (channels averaged), v being each film's variance of
/// the pixel mean (both rendered with the independent sampler, so that it is unbiased): the
/// relative bias² of docs/study.md. Pixels are independent, so se = sd / sqrt(P).
struct Bias {
  double bias2 = 0, se = 0, mean = 0, ref_mean = 0;
};
Bias relative_bias2(const Film& img, const Film& ref) {
  std::vector<double> t;
  Bias b;
  for (int y = 0; y < ref.height(); ++y)
    for (int x = 0; x < ref.width(); ++x) {
      const Color a = img.value(x, y), r = ref.value(x, y);
      const Color va = img.variance_of_mean(x, y), vr = ref.variance_of_mean(x, y);
      double s = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = double(a[c]) - r[c];
        s += (d * d - va[c] - vr[c]) / (double(r[c]) * r[c] + 0.01);
        b.mean += a[c];
        b.ref_mean += r[c];
      }
      t.push_back(s / 3);
    }
  const test::MeanVar mv = test::mean_var(t);
  b.bias2 = mv.mean;
  b.se = std::sqrt(mv.var / t.size());
  b.mean /= 3.0 * t.size();
  b.ref_mean /= 3.0 * t.size();
  return b;
}

RenderOptions render_options(Method m, uint32_t spp, uint64_t seed) {
  RenderOptions o;
  o.method = m;
  o.spp = spp;
  o.seed = seed;
  o.sampler = SamplerKind::Independent;
  o.layers.variance = true;
  return o;
}

// On cornell-diffuse, radiosity with direct light by next-event estimation against a 1024-spp
// path render (32 x 32, both with the independent sampler): the relative bias² (the
// reference's and the radiosity render's own noise subtracted) is radiosity's discretisation
// error. It is measured at two texel densities, 256 and 16384 texels (hierarchical, the
// default) and 256 and 1024 texels (the full matrix), and must fall significantly each time
// (z > 3 on the difference); at 16384 texels it must be under 2e-3. Measured: hierarchical
// 3.6e-2 +- 2.6e-3 and 3.7e-4 +- 1.3e-4, full matrix 3.6e-2 and 1.6e-3 +- 3.7e-4.
TEST(RadiosityRender, CornellDiffuseMatchesPathAsTexelsShrink) {
  Scene scene(load_gltf(test::scene_path("cornell-diffuse")));
  const Camera& cam = scene.data().cameras[0];
  const RenderResult ref =
      test::render_scene(scene, cam, 32, 32, render_options(Method::Path, 1024, 7));
  for (bool hierarchical : {true, false}) {
    std::vector<Bias> b;
    for (uint64_t texels : {256u, hierarchical ? 16384u : 1024u}) {
      RenderOptions o = render_options(Method::Radiosity, 64, 3);
      o.radiosity.hierarchical = hierarchical;
      o.radiosity.lightmap.atlas.texel_budget = texels;
      const RenderResult r = test::render_scene(scene, cam, 32, 32, o);
      b.push_back(relative_bias2(r.film, ref.film));
      std::printf("%s, %llu texels: relative bias^2 %.2e +- %.1e, image mean %.5f (path %.5f)\n",
                  hierarchical ? "hierarchical" : "full matrix",
                  static_cast<unsigned long long>(texels), b.back().bias2, b.back().se,
                  b.back().mean, b.back().ref_mean);
    }
    const double z = (b[0].bias2 - b[1].bias2) / std::sqrt(b[0].se * b[0].se + b[1].se * b[1].se);
    EXPECT_GT(z, 3) << "the discretisation error did not fall significantly";
    if (hierarchical) {
      EXPECT_LT(b[1].bias2, 2e-3);
    }
  }
}

// The shipped furnace (camera inside a closed emissive sphere of albedo 0.5, exact radiance 2
// everywhere): radiosity's image mean agrees with the exact value and with path's within
// their standard errors (two-sided z-tests at alpha = 1e-3) plus a stated discretisation
// bound of 0.2 % (the sphere's facets are planar patches; measured: see the output).
TEST(RadiosityRender, FurnaceAgreesWithExactAndPath) {
  Scene scene(load_gltf(test::scene_path("furnace-0.5")));
  const Camera& cam = scene.data().cameras[0];
  auto mean_se = [](const Film& f) {
    double m = 0, v = 0;
    const double n = 3.0 * f.width() * f.height();
    for (int y = 0; y < f.height(); ++y)
      for (int x = 0; x < f.width(); ++x)
        for (int c = 0; c < 3; ++c) m += f.value(x, y)[c], v += f.variance_of_mean(x, y)[c];
    return std::pair{m / n, std::sqrt(3 * v) / n};  // channels: perfectly correlated, bound
  };
  RenderOptions o = render_options(Method::Radiosity, 16, 5);
  o.radiosity.lightmap.atlas.texel_budget = 4096;
  const auto [rm, rse] = mean_se(test::render_scene(scene, cam, 16, 16, o).film);
  const auto [pm, pse] =
      mean_se(test::render_scene(scene, cam, 16, 16, render_options(Method::Path, 256, 9)).film);
  std::printf("furnace-0.5: radiosity %.5f +- %.5f, path %.5f +- %.5f (exact 2)\n", rm, rse, pm,
              pse);
  const double slack = 0.002 * 2;
  auto p_value = [&](double diff, double se) {
    return test::z_two_sided_p(std::max(0.0, std::fabs(diff) - slack) / se);
  };
  EXPECT_GT(p_value(rm - 2, rse), 1e-3);
  EXPECT_GT(p_value(rm - pm, std::sqrt(rse * rse + pse * pse)), 1e-3);
  EXPECT_LT(rse, 0.01) << "the test lacks power";
}

// ---- the command line

namespace fs = std::filesystem;

class RadiosityCli : public ::testing::Test {
 protected:
  test::TempDir out_{"caustic-radiosity-out"}, cap_{"caustic-radiosity-cap"},
      scenes_{"caustic-radiosity-scenes"};
  /// cornell-diffuse with every material made an ideal mirror (the light still emits).
  std::string mirror_scene() {
    const fs::path src = test::scene_path("cornell-diffuse");
    nlohmann::json doc = nlohmann::json::parse(test::slurp(src));
    for (auto& m : doc["materials"]) {
      m["pbrMetallicRoughness"]["metallicFactor"] = 1.0;
      m["pbrMetallicRoughness"]["roughnessFactor"] = 0.0;
    }
    fs::copy_file(src.parent_path() / "cornell-diffuse.bin",
                  scenes_.path() / "cornell-diffuse.bin");
    const fs::path out = scenes_.path() / "mirrors.gltf";
    std::ofstream(out) << doc.dump();
    return out.string();
  }
  /// Exit 2, exactly one "caustic: error: " line containing `part`, nothing written.
  void expect_usage_error(const test::CommandResult& r, const std::string& part) {
    EXPECT_EQ(r.status, 2) << r.err;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << r.err;
    EXPECT_EQ(lines[0].rfind("caustic: error: ", 0), 0u) << lines[0];
    EXPECT_NE(lines[0].find(part), std::string::npos) << lines[0];
    EXPECT_TRUE(fs::is_empty(out_.path())) << "a failed run left files behind";
  }
};

// Bad values get one error line naming the flag (or the scene), exit status 2 and no output:
// a non-positive or non-numeric tolerance, an unknown solver, radiosity flags without
// radiosity, and a scene with no diffuse surface (all ideal mirrors), for render, bake and maps.
TEST_F(RadiosityCli, BadValuesGiveOneErrorLineAndNoOutput) {
  const std::string scene = test::scene_path("cornell-diffuse");
  const std::string exr = (out_.path() / "out.exr").string();
  const std::string gltf = (out_.path() / "baked.gltf").string();
  const std::string dir = (out_.path() / "maps").string();
  auto render = [&](std::vector<std::string> extra, const std::string& on = "") {
    std::vector<std::string> a = {
        "render",   on.empty() ? scene : on, "-o", exr, "--width", "8", "--spp", "1", "--method",
        "radiosity"};
    a.insert(a.end(), extra.begin(), extra.end());
    return test::run_caustic(a, cap_.path());
  };
  for (const char* t : {"0", "-1e-3", "abc", "1"})
    expect_usage_error(render({"--radiosity-tolerance", t}), "--radiosity-tolerance");
  expect_usage_error(render({"--radiosity-solver", "conjugate-gradient"}), "--radiosity-solver");
  expect_usage_error(render({"--hierarchical", "maybe"}), "--hierarchical");
  expect_usage_error(render({"--radiosity-iterations", "0"}), "--radiosity-iterations");
  expect_usage_error(render({"--lightmap-filter", "1"}), "--lightmap-filter");
  expect_usage_error(test::run_caustic({"render", scene, "-o", exr, "--method", "path",
                                        "--radiosity-solver", "jacobi"},
                                       cap_.path()),
                     "--radiosity-solver");
  const std::string mirrors = mirror_scene();
  expect_usage_error(render({}, mirrors), "no diffuse surface");
  expect_usage_error(test::run_caustic({"bake", scene, "--solver", "radiosity",
                                        "--radiosity-tolerance", "0", "-o", gltf},
                                       cap_.path()),
                     "--radiosity-tolerance");
  expect_usage_error(
      test::run_caustic({"bake", scene, "--solver", "radiosity", "--photons", "1000", "-o", gltf},
                        cap_.path()),
      "--photons");
  expect_usage_error(
      test::run_caustic({"bake", scene, "--solver", "finite-elements", "-o", gltf}, cap_.path()),
      "--solver");
  expect_usage_error(
      test::run_caustic({"bake", mirrors, "--solver", "radiosity", "-o", gltf}, cap_.path()),
      "no diffuse surface");
  expect_usage_error(test::run_caustic({"maps", scene, "--solver", "radiosity",
                                        "--radiosity-solver", "newton", "--out", dir},
                                       cap_.path()),
                     "--radiosity-solver");
  expect_usage_error(
      test::run_caustic({"maps", mirrors, "--solver", "radiosity", "--out", dir}, cap_.path()),
      "no diffuse surface");
  // Every radiosity flag with a good value is accepted by render (so the errors above are
  // about their values, not about unknown flags).
  const test::CommandResult ok =
      render({"--radiosity-solver", "gauss-seidel", "--radiosity-tolerance", "1e-3",
              "--radiosity-iterations", "200", "--radiosity-time", "60", "--hierarchical", "on",
              "--radiosity-refine", "1e-3", "--radiosity-direct", "lightmap", "--lightmap-texels",
              "256", "-q"});
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_TRUE(fs::exists(exr));
}

// caustic bake --solver radiosity writes a baked scene that the loader reads back with
// TEXCOORD_1 on every triangle and each mesh's lightmap images beside it; the EXR holds the
// radiosity solution itself (the same options solved in this process give the same texels, to
// float rounding of the EXR's 32-bit channels: bound 1e-6 relative).
TEST_F(RadiosityCli, BakeWritesAValidBakedScene) {
  const std::string scene = test::scene_path("cornell-diffuse");
  const std::string gltf = (out_.path() / "baked.gltf").string();
  const test::CommandResult r = test::run_caustic(
      {"bake", scene, "--solver", "radiosity", "--lightmap-texels", "2048", "-o", gltf, "-q"},
      cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  testing::internal::CaptureStderr();
  const SceneData baked = load_gltf(gltf);
  testing::internal::GetCapturedStderr();
  const SceneData original = load_gltf(scene);
  ASSERT_EQ(baked.triangles.size(), original.triangles.size());
  for (const Triangle& t : baked.triangles) EXPECT_TRUE(t.has_uv1);
  const nlohmann::json doc = nlohmann::json::parse(test::slurp(gltf));
  std::vector<std::string> exrs;
  for (const auto& node : doc["nodes"])
    if (node.contains("extras") && node["extras"].contains("caustic_lightmap")) {
      const auto& lm = node["extras"]["caustic_lightmap"];
      exrs.push_back(lm["hdr"].get<std::string>());
      EXPECT_TRUE(fs::exists(out_.path() / exrs.back()));
      const int img = doc["textures"][lm["texture"].get<int>()]["source"];
      EXPECT_TRUE(fs::exists(out_.path() / doc["images"][img]["uri"].get<std::string>()));
    }
  ASSERT_EQ(exrs.size(), original.meshes.size());
  Scene s(load_gltf(scene));
  RadiosityOptions o;
  o.lightmap.atlas.texel_budget = 2048;
  Lightmaps maps(s.data(), o.lightmap);
  solve_radiosity(s, maps, o, true);
  ASSERT_EQ(maps.grids().size(), exrs.size());
  for (size_t m = 0; m < exrs.size(); ++m) {
    const Image img = read_image((out_.path() / exrs[m]).string());
    const LightmapGrid& g = maps.grids()[m];
    ASSERT_EQ(size_t(img.width) * img.height, g.area.size());
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const Color want = g.value[0][size_t(y) * img.width + x];
        const Color got = img.rgb(x, y);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(got[c], want[c], 1e-6f * (1 + want[c]));
      }
  }
}

// caustic maps --solver radiosity dumps the radiosity lightmaps (one EXR + PNG per mesh), the
// residual of every iteration as a plot (residual.svg) and in maps.json, with the energy
// figures; the last solve's final residual is within the tolerance.
TEST_F(RadiosityCli, MapsDumpsLightmapsAndResidualPlot) {
  const fs::path dir = out_.path() / "m";
  const test::CommandResult r = test::run_caustic({"maps",
                                                   test::scene_path("cornell-diffuse"),
                                                   "--solver",
                                                   "radiosity",
                                                   "--radiosity-solver",
                                                   "shooting",
                                                   "--lightmap-texels",
                                                   "2048",
                                                   "--photons",
                                                   "2000",
                                                   "--caustic-photons",
                                                   "0",
                                                   "--shadow-photons",
                                                   "0",
                                                   "--width",
                                                   "8",
                                                   "--spp",
                                                   "1",
                                                   "--out",
                                                   dir.string(),
                                                   "-q"},
                                                  cap_.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(test::slurp(dir / "maps.json"));
  EXPECT_EQ(j["lightmaps"]["solver"], "radiosity");
  ASSERT_EQ(j["lightmaps"]["meshes"].size(), 4u);
  for (const auto& m : j["lightmaps"]["meshes"]) {
    EXPECT_TRUE(fs::exists(dir / m["file"].get<std::string>()));
    const std::string png = m["file"].get<std::string>();
    EXPECT_TRUE(fs::exists(dir / (png.substr(0, png.size() - 4) + ".png")));
  }
  const nlohmann::json& rad = j["radiosity"];
  EXPECT_EQ(rad["solver"], "shooting");
  ASSERT_GE(rad["history"].size(), 1u);
  size_t points = 0;
  for (const auto& pass : rad["history"]) points += pass["iterations"].size();
  EXPECT_GE(points, 2u);
  const auto& last = rad["history"].back()["iterations"].back();
  EXPECT_LE(last["residual"].get<double>(), RadiosityOptions().tolerance);
  EXPECT_NEAR(last["unshot_W"].get<double>(),
              last["residual"].get<double>() * rad["emitted_W"].get<double>(), 1e-9);
  const std::string svg = test::slurp(dir / "residual.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("residual"), std::string::npos);
  EXPECT_NE(svg.find("<path"), std::string::npos) << "no line drawn";
}

}  // namespace
}  // namespace caustic
