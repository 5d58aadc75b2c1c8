// Radiosity, measured in one run on the diffuse Cornell box (or --scene NAME):
//  1. the solver's time against the patch count, for the full O(n^2) matrix and for
//     hierarchical links, along a ladder of texel budgets: patches, links, the seconds of the
//     form factors (links and per-leaf factors), of the solve and in all, and the exponents of
//     a least-squares fit of log seconds (and log links) against log patches;
//  2. form factors per second as a fraction of shadow rays per second: the rate at which the
//     full matrix estimates leaf-to-leaf links (each with its point-to-polygon form factors and
//     its shadow rays), and the rate of point-to-patch form factors alone, each against the rate
//     of shadow rays between the same patches' quadrature points (the rays the links trace).
// Every timing uses all threads; on a loaded machine the figures are noisy (the ratios of part
// 2 less so: both rates run back to back).
//
// usage: bench_radiosity [--scene NAME] [--full-max N] [--hier-max N]
//        (default: cornell-diffuse, 4096, 262144 texels)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "radiosity/elements.h"
#include "radiosity/form_factor.h"
#include "radiosity/links.h"
#include "radiosity/radiosity.h"
#include "scenes/loader.h"

using namespace caustic;
using namespace caustic::radiosity;

namespace {

/// Slope of the least-squares line through (log x, log y).
double loglog_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  for (size_t i = 0; i < x.size(); ++i) mx += std::log(x[i]), my += std::log(y[i]);
  mx /= double(x.size()), my /= double(x.size());
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double dx = std::log(x[i]) - mx;
    sxy += dx * (std::log(y[i]) - my);
    sxx += dx * dx;
  }
  return sxx > 0 ? sxy / sxx : 0.0;
}

struct Ladder {
  std::vector<double> patches, links, factor_s, solve_s, total_s;
};

void ladder(const Scene& scene, bool hierarchical, uint64_t lo, uint64_t hi) {
  std::printf("\n== %s: time against patches\n",
              hierarchical ? "hierarchical links (BF oracle, push-pull)" : "full matrix");
  std::printf("%10s %10s %12s %14s %12s %10s %10s\n", "texels", "patches", "links", "leaf factors",
              "factors s", "solve s", "total s");
  Ladder l;
  for (uint64_t budget = lo; budget <= hi; budget *= 4) {
    RadiosityOptions o;
    o.hierarchical = hierarchical;
    o.lightmap.atlas.texel_budget = budget;
    Timer t;
    Lightmaps maps(scene.data(), o.lightmap);
    const RadiosityReport r = solve_radiosity(scene, maps, o, true);
    const double total = t.seconds();
    std::printf("%10llu %10llu %12llu %14llu %12.3f %10.3f %10.3f\n",
                static_cast<unsigned long long>(maps.texels()),
                static_cast<unsigned long long>(r.leaves), static_cast<unsigned long long>(r.links),
                static_cast<unsigned long long>(r.leaf_factors), r.links_seconds, r.solve_seconds,
                total);
    l.patches.push_back(double(r.leaves));
    l.links.push_back(double(r.links));
    l.factor_s.push_back(r.links_seconds);
    l.solve_s.push_back(r.solve_seconds);
    l.total_s.push_back(total);
  }
  std::printf(
      "fitted exponents against patches: links %.2f, form-factor seconds %.2f, solve "
      "seconds %.2f, total seconds %.2f\n",
      loglog_slope(l.patches, l.links), loglog_slope(l.patches, l.factor_s),
      loglog_slope(l.patches, l.solve_s), loglog_slope(l.patches, l.total_s));
}

void rates(const Scene& scene) {
  RadiosityOptions o;
  o.lightmap.atlas.texel_budget = 1024;
  Lightmaps maps(scene.data(), o.lightmap);
  const Elements e(scene, maps, o.points_per_side);
  std::vector<uint32_t> leaves;
  for (uint32_t c = 0; c < e.cells().size(); ++c)
    if (e.cells()[c].leaf()) leaves.push_back(c);
  std::printf("\n== form factors per second against shadow rays per second (%zu patches)\n",
              leaves.size());
  // The full matrix: every pair of leaf nodes, with its form factors and shadow rays.
  LinkCounts counts;
  Timer tl;
  const std::vector<Link> links = full_matrix_links(scene, e, counts);
  const double link_s = tl.seconds();
  // Point-to-patch form factors alone (no rays), single-threaded over the same leaf pairs.
  Pcg32 rng(3);
  const size_t samples = 2000000;
  double sink = 0;
  Timer tf;
  for (size_t i = 0; i < samples; ++i) {
    const uint32_t a = leaves[rng.next_u32() % leaves.size()];
    const uint32_t b = leaves[rng.next_u32() % leaves.size()];
    const Point& x = e.points(a)[0];
    sink += node_form_factor(e, x.p, x.n, node_of(b, 0));
  }
  const double ff_s = tf.seconds();
  // Shadow rays between the same quadrature points, single-threaded.
  uint64_t arrived = 0;
  Timer tr;
  for (size_t i = 0; i < samples; ++i) {
    const uint32_t a = leaves[rng.next_u32() % leaves.size()];
    const uint32_t b = leaves[rng.next_u32() % leaves.size()];
    if (a == b) continue;
    arrived += mutually_visible(scene, e.points(a)[0], e.points(b)[0]);
  }
  const double ray_s = tr.seconds();
  // The full matrix's shadow rays alone, at its own parallelism, for its rate's comparison.
  const double rays_per_s = double(samples) / ray_s;
  const double ff_per_s = double(samples) / ff_s;
  const double pairs_per_s = double(counts.pairs) / link_s;
  std::printf("shadow rays (1 thread):                 %12.0f /s\n", rays_per_s);
  std::printf("point-to-patch form factors (1 thread): %12.0f /s   ratio to rays %.3f\n", ff_per_s,
              ff_per_s / rays_per_s);
  std::printf(
      "full-matrix links (all threads):        %12.0f /s   (%llu pairs, %llu rays, %.2f "
      "rays and %.2f point form factors per pair, %zu links kept, %.1f s)\n",
      pairs_per_s, static_cast<unsigned long long>(counts.pairs),
      static_cast<unsigned long long>(counts.rays), double(counts.rays) / counts.pairs,
      double(counts.evaluations) / counts.pairs, links.size(), link_s);
  std::printf("  (checksums %.3f, %llu)\n", sink, static_cast<unsigned long long>(arrived));
}

}  // namespace

int main(int argc, char** argv) {
  std::string name = "cornell-diffuse";
  uint64_t full_max = 4096, hier_max = 262144;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--scene")
      name = argv[i + 1];
    else if (a == "--full-max")
      full_max = std::strtoull(argv[i + 1], nullptr, 10);
    else if (a == "--hier-max")
      hier_max = std::strtoull(argv[i + 1], nullptr, 10);
    else {
      std::fprintf(stderr, "bench_radiosity: unknown flag %s\n", argv[i]);
      return 2;
    }
  }
  const std::string path =
      std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + name + "/" + name + ".gltf";
  Scene scene(load_gltf(path));
  std::printf("radiosity on %s (%zu triangles); default options but the links and texels\n",
              name.c_str(), scene.triangles().size());
  ladder(scene, false, 256, full_max);
  ladder(scene, true, 1024, hier_max);
  rates(scene);
  return 0;
}
