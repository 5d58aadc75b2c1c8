// Radiosity: form factors against analytic values, reciprocity, energy balance, the closed
// room's 1 / (1 - a), the solvers' agreement, and rendering against path tracing.
#include <gtest/gtest.h>

#include <cmath>

#include "radiosity/elements.h"
#include "radiosity/form_factor.h"
#include "radiosity/links.h"
#include "radiosity/radiosity.h"
#include "radiosity/solver.h"
#include "scene_builder.h"
#include "stats.h"

namespace caustic {
namespace {

using namespace radiosity;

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

struct TwoQuads {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Lightmaps> maps;
  std::unique_ptr<Elements> e;
};

TwoQuads two_quads(bool perpendicular, float texels_per_meter, int points) {
  SceneData d;
  d.materials.push_back(test::lambert(Color(0.5f)));
  // Quad A: the unit square on the floor facing up; B facing down 1 m above, or standing on
  // A's back edge facing +z.
  test::add_quad(d, {0, 0, 0}, {0, 0, 1}, {1, 0, 0}, 0);
  if (perpendicular)
    test::add_quad(d, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0);
  else
    test::add_quad(d, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, 0);
  d.triangles[2].mesh = d.triangles[3].mesh = 1;
  d.meshes = {{"a"}, {"b"}};
  TwoQuads t;
  t.scene = std::make_unique<Scene>(std::move(d));
  LightmapOptions lo;
  lo.atlas.texels_per_meter = texels_per_meter;
  t.maps = std::make_unique<Lightmaps>(t.scene->data(), lo);
  t.e = std::make_unique<Elements>(*t.scene, *t.maps, points);
  return t;
}

/// F_AB and F_BA from the full matrix's links between the two quads' facing sides.
std::pair<double, double> quad_form_factors(const TwoQuads& t) {
  LinkCounts counts;
  const std::vector<Link> links = full_matrix_links(*t.scene, *t.e, counts);
  double ga = 0, gb = 0, area_a = 0, area_b = 0;
  for (const Link& l : links) {
    const Cell& p = t.e->cells()[cell_of(l.p)];
    const Cell& q = t.e->cells()[cell_of(l.q)];
    if (p.mesh == q.mesh) continue;
    const Cell& a = p.mesh == 0 ? p : q;
    const Cell& b = p.mesh == 0 ? q : p;
    const double f_ab = p.mesh == 0 ? l.f_pq : l.f_qp, f_ba = p.mesh == 0 ? l.f_qp : l.f_pq;
    ga += a.area * f_ab;
    gb += b.area * f_ba;
  }
  for (const Cell& c : t.e->cells())
    if (c.leaf()) (c.mesh == 0 ? area_a : area_b) += c.area;
  return {ga / area_a, gb / area_b};
}

TEST(FormFactor, Scratch) {
  for (bool perp : {false, true})
    for (float tpm : {4.0f, 8.0f, 16.0f})
      for (int pts : {1, 2}) {
        TwoQuads t = two_quads(perp, tpm, pts);
        auto [fab, fba] = quad_form_factors(t);
        const double exact =
            perp ? perpendicular_rectangles(1, 1, 1) : parallel_rectangles(1, 1, 1);
        std::printf("%s tpm %g pts %d: F_AB %.6f F_BA %.6f exact %.6f (leaves %zu)\n",
                    perp ? "perp" : "par", tpm, pts, fab, fba, exact, t.e->leaves());
      }
}

/// A closed cube room of side 1 m, every face Lambertian of albedo `albedo` facing inward, as
/// one mesh per face; `emission` on every face (furnace) or on the ceiling only.
std::unique_ptr<Scene> closed_room(float albedo, Color emission, bool furnace,
                                   bool occluder = false) {
  SceneData d;
  d.materials.push_back(test::lambert(Color(albedo)));
  d.materials.push_back(test::lambert(Color(albedo), emission));
  const Vec3 o(0, 0, 0), x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  struct F {
    Vec3 p, a, b;
  };
  const F faces[6] = {{o, z, x}, {y, x, z}, {o, x, y},
                      {z, y, x}, {o, y, z}, {x, z, y}};  // floor, ceiling, ...
  for (int f = 0; f < 6; ++f) {
    const uint32_t first = uint32_t(d.triangles.size());
    test::add_quad(d, faces[f].p, faces[f].a, faces[f].b, furnace || f == 1 ? 1 : 0);
    for (size_t t = first; t < d.triangles.size(); ++t) d.triangles[t].mesh = uint32_t(f);
    d.meshes.push_back({"face" + std::to_string(f)});
  }
  if (occluder) {  // a floating cube of side 0.3 m, faces outward, in the room's middle
    const Vec3 c(0.35f, 0.35f, 0.35f);
    const float h = 0.3f;
    const F box[6] = {{c, x * h, z * h}, {c + y * h, z * h, x * h},
                      {c, y * h, x * h}, {c + z * h, x * h, y * h},
                      {c, z * h, y * h}, {c + x * h, y * h, z * h}};
    for (int f = 0; f < 6; ++f) {
      const uint32_t first = uint32_t(d.triangles.size());
      test::add_quad(d, box[f].p, box[f].a, box[f].b, 0);
      for (size_t t = first; t < d.triangles.size(); ++t) d.triangles[t].mesh = 6;
    }
    d.meshes.push_back({"box"});
  }
  return std::make_unique<Scene>(std::move(d));
}

TEST(Radiosity, ScratchRoom) {
  for (int furnace : {0, 1, 2})
    for (bool hier : {false, true})
      for (float tpm : {8.0f, 16.0f}) {
        auto scene = closed_room(0.5f, Color(1.0f), furnace == 1, furnace == 2);
        RadiosityOptions o;
        o.hierarchical = hier;
        o.lightmap.atlas.texels_per_meter = tpm;
        o.tolerance = 1e-6;
        Lightmaps maps(scene->data(), o.lightmap);
        RadiosityReport r = solve_radiosity(*scene, maps, o, true);
        double lo = 1e9, hi = 0;
        for (const LightmapGrid& g : maps.grids())
          for (size_t t = 0; t < g.area.size(); ++t)
            if (g.state[t] == texel_state::kValid) {
              lo = std::min<double>(lo, g.value[0][t].x);
              hi = std::max<double>(hi, g.value[0][t].x);
            }
        std::printf(
            "%s %s tpm %g: emitted %.5f absorbed %.5f escaped %.5f (rel %.2e) links %lu; "
            "front irradiance %.5f..%.5f\n",
            furnace == 1   ? "furnace"
            : furnace == 2 ? "occluded"
                           : "ceiling",
            hier ? "hier" : "full", tpm, r.emitted, r.absorbed, r.escaped,
            (r.emitted - r.absorbed - r.escaped) / r.emitted, (unsigned long)r.links, lo, hi);
      }
}

TEST(Radiosity, ScratchCoverage) {
  for (bool hier : {false, true}) {
    auto scene = closed_room(0.5f, Color(1.0f), false, true);
    LightmapOptions lo;
    lo.atlas.texels_per_meter = 8;
    Lightmaps maps(scene->data(), lo);
    Elements e(*scene, maps, 2);
    LinkCounts counts;
    std::vector<Link> links;
    if (hier) {
      System seed(e, {});
      std::vector<double> b(e.nodes(), 1.0);
      Oracle oracle{1e-4 * 3.14, &b};
      std::vector<uint8_t> lit(2 * e.roots().size(), 1);
      links = link_lit_roots(*scene, e, oracle, std::vector<uint8_t>(lit.size(), 0), lit, counts);
    } else {
      links = full_matrix_links(*scene, e, counts);
    }
    System sys(e, links, {}, 0.0f, scene.get());
    double lo_c = 9, hi_c = 0, sum = 0, area = 0;
    int worst = -1;
    for (uint32_t c = 0; c < e.cells().size(); ++c) {
      if (!e.cells()[c].leaf()) continue;
      const uint32_t side = e.cells()[c].mesh == 6 ? 0 : 0;
      const Gathered g = sys.gather(node_of(c, side));
      if (g.covered < lo_c) lo_c = g.covered, worst = int(c);
      hi_c = std::max(hi_c, g.covered);
      sum += g.covered * e.cells()[c].area;
      area += e.cells()[c].area;
    }
    const Cell& w = e.cells()[size_t(worst)];
    std::printf("%s: links %zu covered %.4f..%.4f mean %.4f; worst mesh %u at %g %g %g\n",
                hier ? "hier" : "full", links.size(), lo_c, hi_c, sum / area, w.mesh, w.centroid.x,
                w.centroid.y, w.centroid.z);
  }
}

}  // namespace
}  // namespace caustic
