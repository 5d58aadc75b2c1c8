// Radiosity into lightmaps: elements, links, solve, gather (see radiosity/radiosity.h).
#include "radiosity/radiosity.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <stdexcept>

#include "core/progress.h"
#include "core/stats.h"

namespace caustic::radiosity {

namespace {

bool known_solver(SolverKind s) {
  return s == SolverKind::Jacobi || s == SolverKind::GaussSeidel || s == SolverKind::Shooting;
}

bool in_open_unit_interval(double v) { return v > 0 && v < 1; }  // false for NaN

template <class T>
bool in_range(T v, T lo, T hi) {
  return v >= lo && v <= hi;
}

}  // namespace

void RadiosityOptions::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument(what); };
  if (!known_solver(solver)) fail("unknown radiosity solver");
  if (!in_open_unit_interval(tolerance)) fail("radiosity tolerance must be in (0, 1)");
  if (!in_range<uint32_t>(max_iterations, 1, 1000000))
    fail("radiosity iterations must be in 1..1000000");
  if (!(time_budget >= 0) || !std::isfinite(time_budget))
    fail("radiosity time budget must be finite and >= 0 seconds");
  if (!in_open_unit_interval(refine)) fail("radiosity refinement threshold must be in (0, 1)");
  if (!in_range(passes, 1, 16)) fail("radiosity refinement passes must be in 1..16");
  if (!in_range(points_per_side, 1, 4))
    fail("radiosity quadrature points per texel side must be in 1..4");
  lightmap.validate();
}

namespace {

/// Irradiance at a point (normal n, the side's) from the lights that are no patches: point,
/// spot and directional lights, each with one shadow ray.
Color punctual_irradiance(const Scene& scene, const Point& x, Vec3 n) {
  Color e;
  for (const Light& l : scene.lights().lights()) {
    Vec3 wi;
    Color li;
    float dist = kInf;
    if (l.kind == LightKind::Point || l.kind == LightKind::Spot) {
      const Vec3 d = l.position - x.p;
      const float d2 = length_squared(d);
      if (!(d2 > 0)) continue;
      dist = std::sqrt(d2);
      wi = d / dist;
      const float f =
          l.kind == LightKind::Spot ? LightSet::spot_falloff(l, dot(-wi, l.direction)) : 1.0f;
      li = l.intensity * (f / d2);
    } else if (l.kind == LightKind::Directional) {
      wi = -l.direction;
      li = l.intensity;
    } else {
      continue;
    }
    const float c = dot(wi, n);
    if (!(c > 0) || is_black(li)) continue;
    const Vec3 o = offset_ray_origin(x.p, Vec3(x.error), x.n, wi);
    const float tmax = std::isinf(dist) ? kInf : length(l.position - o) * (1 - 1e-4f);
    if (!scene.occluded({o, wi, tmax})) e += li * c;
  }
  return e;
}

/// Punctual irradiance of every leaf cell's two sides (zero for other cells).
std::vector<std::array<Color, 2>> punctual_light(const Scene& scene, const Elements& e) {
  std::vector<std::array<Color, 2>> out(e.cells().size());
  bool any = false;
  for (const Light& l : scene.lights().lights())
    any |=
        l.kind == LightKind::Point || l.kind == LightKind::Spot || l.kind == LightKind::Directional;
  if (!any) return out;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, e.cells().size(), 256), [&](const auto& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      if (!e.cells()[c].leaf()) continue;
      for (uint32_t s = 0; s < 2; ++s) {
        Color sum;
        double w = 0;
        for (const Point& x : e.points(uint32_t(c))) {
          sum += punctual_irradiance(scene, x, Elements::facing(x.n, s)) * x.weight;
          w += x.weight;
        }
        out[c][s] = w > 0 ? sum / float(w) : Color();
      }
    }
  });
  return out;
}

/// Every link whose receiver is bigger than a texel gets exact per-leaf form factors (System's
/// `exact` 0): the links of a leaf and of its ancestors then tile its hemisphere exactly, so the
/// closed furnace is exact at every texel (measured 1e-6). The plane approximation of the form
/// factor across receivers larger than a quarter of their distance (0.25) halves the factors'
/// cost but was off by up to 3 % there. The factors are cached across refinement passes.
constexpr float kExactLeaves = 0.0f;

/// Emitted, absorbed and escaped power of the solution: what the leaves emit, what they
/// absorb of the irradiance their links bring, and what leaves them toward no patch (one
/// minus the sum of their form factors).
void energy_balance(const System& sys, RadiosityReport& rep) {
  rep.emitted = rep.absorbed = rep.escaped = 0;
  for (uint32_t c : sys.leaf_cells())
    for (uint32_t s = 0; s < 2; ++s) {
      const uint32_t leaf = node_of(c, s);
      const Gathered g = sys.gather(leaf);
      const double area = sys.area(leaf);
      rep.emitted += area * channel_mean(sys.emission(leaf));
      rep.absorbed += area * channel_mean((Color(1.0f) - sys.reflectance(leaf)) * g.full);
      rep.escaped += area * channel_mean(sys.radiosity()[leaf]) * (1 - g.covered);
    }
}

/// Which roots (nodes 2 r + side, Elements::roots() order) have light.
std::vector<uint8_t> lit_roots(const Elements& e, const std::vector<double>& brightness) {
  std::vector<uint8_t> lit;
  for (uint32_t r : e.roots())
    for (uint32_t s = 0; s < 2; ++s) lit.push_back(brightness[node_of(r, s)] > 0);
  return lit;
}

/// Writes the gathered irradiance of every leaf into its texel of the lightmaps.
void write_texels(const System& sys, const std::vector<std::array<Color, 2>>& punctual,
                  Lightmaps& maps, Color ambient, RadiosityReport& rep) {
  const Elements& e = sys.elements();
  std::vector<std::array<std::vector<Color>, 4>> values(maps.grids().size());
  for (size_t m = 0; m < values.size(); ++m)
    for (auto& v : values[m]) v.assign(maps.grids()[m].area.size(), Color());
  Timer timer;
  std::vector<uint32_t> leaves;
  for (uint32_t c = 0; c < e.cells().size(); ++c)
    if (e.cells()[c].leaf()) leaves.push_back(c);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 64), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Cell& c = e.cells()[leaves[i]];
      const LightmapGrid& g = maps.grids()[c.mesh];
      const size_t t = g.index(c.x0, c.y0);
      if (g.owner[t] != int32_t(c.chart)) continue;  // another chart's texel (a shared one)
      for (uint32_t s = 0; s < 2; ++s) {
        const Gathered gl = sys.gather(node_of(leaves[i], s));
        const Color full = gl.full + punctual[leaves[i]][s] + (gl.covered > 0 ? ambient : Color());
        const Color direct = gl.direct + punctual[leaves[i]][s];
        values[c.mesh][s * 2][t] = full;
        values[c.mesh][s * 2 + 1][t] = vmax(full - direct, Color());
      }
    }
  });
  maps.set_texels(values);
  rep.gather_seconds = timer.seconds();
}

void add_counts(RadiosityReport& rep, const LinkCounts& counts) {
  rep.pairs += counts.pairs;
  rep.rays += counts.rays;
  rep.evaluations += counts.evaluations;
}

}  // namespace

RadiosityReport solve_radiosity(const Scene& scene, Lightmaps& maps, const RadiosityOptions& o,
                                bool quiet) {
  o.validate();
  RadiosityReport rep;
  Timer timer;
  const Elements e(scene, maps, o.points_per_side);
  const std::vector<std::array<Color, 2>> punctual = punctual_light(scene, e);
  std::vector<std::array<Color, 2>> injected(punctual.size());
  for (size_t c = 0; c < punctual.size(); ++c)
    for (int s = 0; s < 2; ++s)
      injected[c][size_t(s)] = e.cells()[c].reflectance * punctual[c][size_t(s)];
  rep.cells = e.cells().size();
  rep.leaves = e.leaves();
  rep.elements_seconds = timer.seconds();

  SolveOptions so;
  so.solver = o.solver;
  so.max_iterations = o.max_iterations;
  so.time_budget = o.time_budget;
  so.quiet = quiet;
  Timer link_timer;
  LinkCounts counts;
  std::vector<Link> links;
  std::vector<uint8_t> lit;
  if (o.hierarchical) {
    const System seed(e, {}, injected);
    const std::vector<double> brightness = seed.brightness();
    lit = lit_roots(e, brightness);
    const Oracle oracle{o.refine * seed.emitted_power(), &brightness};
    links = link_lit_roots(scene, e, oracle, std::vector<uint8_t>(lit.size(), 0), lit, counts);
  } else {
    links = full_matrix_links(scene, e, counts);
  }
  add_counts(rep, counts);
  rep.links_seconds += link_timer.seconds();
  rep.links_per_pass.push_back(links.size());
  std::unique_ptr<System> sys;
  FactorCache cache;
  std::vector<Color> previous;
  bool last = !o.hierarchical;
  for (int pass = 1;; ++pass) {
    link_timer = Timer();
    sys = std::make_unique<System>(e, links, injected, kExactLeaves, &scene, &cache);
    rep.leaf_factors = sys->leaf_factors();
    rep.leaf_factors_computed += sys->leaf_factors_computed();
    rep.links_seconds += link_timer.seconds();
    if (!previous.empty() && o.solver != SolverKind::Shooting) sys->start_from(previous);
    so.tolerance = last ? o.tolerance : std::max(o.tolerance, 1e-2);  // loose until the last
    so.label = o.hierarchical ? "radiosity pass " + std::to_string(pass) : "radiosity";
    Timer solve_timer;
    rep.history = sys->solve(so);
    rep.pass_history.push_back({uint32_t(pass), links.size(), rep.history});
    rep.solve_seconds += solve_timer.seconds();
    rep.iterations += rep.history.back().iteration;
    rep.passes = uint32_t(pass);
    if (last) break;
    // Split the links the new radiosities make too coarse (within the pass budget), and link
    // the roots light has newly reached (always: else their light would be lost).
    link_timer = Timer();
    const std::vector<double> brightness = sys->brightness();
    // Against the power the patches send out, not what the lights emit: where light bounces
    // many times (a furnace of albedo 0.999 sends out 1000 times what it emits) the
    // threshold stays a share of the light in the scene, not of its source.
    const Oracle oracle{o.refine * sys->exitant_power(), &brightness};
    LinkCounts more;
    uint64_t changed = 0;
    if (pass < o.passes) links = refine_links(scene, e, links, oracle, more, changed);
    const std::vector<uint8_t> now = lit_roots(e, brightness);
    const std::vector<Link> added = link_lit_roots(scene, e, oracle, lit, now, more);
    links.insert(links.end(), added.begin(), added.end());
    lit = now;
    add_counts(rep, more);
    rep.links_seconds += link_timer.seconds();
    rep.links_per_pass.push_back(links.size());
    last = added.empty() && (changed == 0 || pass + 1 >= o.passes);
    previous = sys->radiosity();
  }
  rep.links = links.size();
  rep.residual = rep.history.back().residual;
  rep.ambient = sys->ambient();
  rep.tail_rate = sys->tail_rate();
  rep.converged = rep.residual <= o.tolerance;
  energy_balance(*sys, rep);
  write_texels(*sys, punctual, maps, rep.ambient, rep);
  return rep;
}

}  // namespace caustic::radiosity
