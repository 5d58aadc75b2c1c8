// The radiosity solvers: Jacobi, Gauss-Seidel and Southwell shooting over links (see
// radiosity/solver.h).
#include "radiosity/solver.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <queue>
#include <stdexcept>

#include "core/progress.h"
#include "core/stats.h"
#include "radiosity/form_factor.h"

namespace caustic::radiosity {

SolverKind parse_solver(std::string_view name) {
  if (name == "jacobi") return SolverKind::Jacobi;
  if (name == "gauss-seidel") return SolverKind::GaussSeidel;
  if (name == "shooting") return SolverKind::Shooting;
  throw std::invalid_argument("unknown radiosity solver '" + std::string(name) +
                              "' (expected jacobi, gauss-seidel or shooting)");
}

std::string_view solver_name(SolverKind s) {
  switch (s) {
    case SolverKind::Jacobi:
      return "jacobi";
    case SolverKind::GaussSeidel:
      return "gauss-seidel";
    case SolverKind::Shooting:
      return "shooting";
  }
  return "?";
}

namespace {

/// An RGB value in double, for sums of many small increments.
struct Rgb64 {
  double v[3] = {0, 0, 0};
  Rgb64() = default;
  explicit Rgb64(Color c) : v{c.x, c.y, c.z} {}
  Rgb64& operator+=(const Rgb64& o) {
    for (int k = 0; k < 3; ++k) v[k] += o.v[k];
    return *this;
  }
  Rgb64 scaled(double s) const {
    Rgb64 r;
    for (int k = 0; k < 3; ++k) r.v[k] = v[k] * s;
    return r;
  }
  /// this x rho x f, channel by channel.
  Rgb64 times(Color rho, double f) const {
    Rgb64 r;
    for (int k = 0; k < 3; ++k) r.v[k] = v[k] * rho[k] * f;
    return r;
  }
  double mean_times(Color c) const { return (v[0] * c.x + v[1] * c.y + v[2] * c.z) / 3.0; }
  Color color() const { return Color(float(v[0]), float(v[1]), float(v[2])); }
};

/// An irradiance that varies linearly over space: c + (g[0] . x, g[1] . x, g[2] . x), in
/// double so that the sums of many links' planes do not cancel away their digits.
struct Linear {
  double c[3] = {0, 0, 0};
  double g[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  /// Adds (mean + grad . (x - at)) b.
  void add(float mean, Vec3 grad, Vec3 at, Color b) {
    const double off = double(grad.x) * at.x + double(grad.y) * at.y + double(grad.z) * at.z;
    for (int k = 0; k < 3; ++k) {
      c[k] += (mean - off) * b[k];
      g[k][0] += double(grad.x) * b[k], g[k][1] += double(grad.y) * b[k],
          g[k][2] += double(grad.z) * b[k];
    }
  }
  void add(const Linear& o) {
    for (int k = 0; k < 3; ++k) {
      c[k] += o.c[k];
      for (int j = 0; j < 3; ++j) g[k][j] += o.g[k][j];
    }
  }
  Color at(Vec3 x) const {
    Color r;
    for (int k = 0; k < 3; ++k) r[k] = float(c[k] + g[k][0] * x.x + g[k][1] * x.y + g[k][2] * x.z);
    return r;
  }
};

}  // namespace

System::System(const Elements& e, const std::vector<Link>& links,
               const std::vector<std::array<Color, 2>>& injected, float exact, const Scene* scene,
               FactorCache* cache)
    : e_(e) {
  const size_t n = e.nodes(), cells = e.cells().size();
  area_.resize(n);
  rho_.resize(n);
  emission_.resize(n);
  parent_.assign(n, -1);
  rank_.assign(cells, 0);
  first_.assign(cells, 0);
  count_.assign(cells, 0);
  // Cells are stored children first (and each subtree's leaves in a row), so one ascending
  // pass pulls every sum up and numbers the leaves depth first.
  for (uint32_t c = 0; c < cells; ++c) {
    const Cell& cell = e.cells()[c];
    if (cell.leaf()) {
      rank_[c] = first_[c] = uint32_t(leaves_.size());
      count_[c] = 1;
      leaves_.push_back(c);
    } else {
      first_[c] = first_[uint32_t(cell.child[0])];
      count_[c] = count_[uint32_t(cell.child[0])] + count_[uint32_t(cell.child[1])];
    }
    for (uint32_t s = 0; s < 2; ++s) {
      const uint32_t node = node_of(c, s);
      area_[node] = cell.area;
      rho_[node] = cell.reflectance;
      if (cell.parent >= 0) parent_[node] = int32_t(node_of(uint32_t(cell.parent), s));
      if (cell.leaf()) {
        emission_[node] = e.emission(node) + (injected.empty() ? Color() : injected[c][s]);
        emitted_ += cell.area * channel_mean(emission_[node]);
        continue;
      }
      Color sum;
      for (int32_t ch : cell.child) {
        const uint32_t cn = node_of(uint32_t(ch), s);
        sum += emission_[cn] * float(area_[cn]);
      }
      emission_[node] = sum / float(cell.area);
    }
  }
  b_ = emission_;
  u_.assign(n, Color());
  begin_.assign(n + 1, 0);
  for (const Link& l : links) {
    ++begin_[l.p + 1];
    if (l.q != l.p) ++begin_[l.q + 1];
  }
  for (size_t i = 0; i < n; ++i) begin_[i + 1] += begin_[i];
  entries_.resize(begin_[n]);
  std::vector<uint32_t> fill(begin_.begin(), begin_.end() - 1), partner(entries_.size());
  for (const Link& l : links) {
    if (l.p == l.q) {
      const float f = 0.5f * (l.f_pq + l.f_qp);
      const Vec3 g = (l.g_pq + l.g_qp) * 0.5f;
      partner[fill[l.p]] = fill[l.p];
      entries_[fill[l.p]++] = {l.p, f, f, g, g, l.visibility, l.partial, kNone, kNone};
      continue;
    }
    partner[fill[l.p]] = fill[l.q];
    partner[fill[l.q]] = fill[l.p];
    entries_[fill[l.p]++] = {l.q,          l.f_pq,    l.f_qp, l.g_pq, l.g_qp,
                             l.visibility, l.partial, kNone,  kNone};
    entries_[fill[l.q]++] = {l.p,          l.f_qp,    l.f_pq, l.g_qp, l.g_pq,
                             l.visibility, l.partial, kNone,  kNone};
  }
  compute_factors(exact, scene, cache);
  // Each entry learns where its partner's factors are (the direction it shoots in); then each
  // node's entries with factors go first.
  for (size_t k = 0; k < entries_.size(); ++k)
    entries_[k].shoot_factors = entries_[partner[k]].factors;
  exact_end_.resize(n);
  for (size_t a = 0; a < n; ++a) {
    auto first = entries_.begin() + begin_[a], last = entries_.begin() + begin_[a + 1];
    exact_end_[a] = uint32_t(
        std::stable_partition(first, last, [](const Entry& en) { return en.factors != kNone; }) -
        entries_.begin());
  }
}

System::ExactWork System::place_exact_factors(float exact, const FactorCache* cache) {
  // Which entries get exact per-leaf factors, and where they go; those an earlier system of
  // the same elements computed come from the cache.
  ExactWork work;
  for (uint32_t a = 0; a < nodes(); ++a) {
    const Cell& ac = e_.cells()[cell_of(a)];
    if (ac.leaf()) continue;
    const float ra = 0.5f * length(ac.bounds.extent());
    for (uint32_t k = begin_[a]; k < begin_[a + 1]; ++k) {
      Entry& en = entries_[k];
      const Cell& qc = e_.cells()[cell_of(en.node)];
      const float dist =
          length(qc.bounds.center() - ac.bounds.center()) - 0.5f * length(qc.bounds.extent());
      if (!(ra > exact * dist)) continue;
      en.factors = uint32_t(factors_.size());
      const uint32_t count = count_[cell_of(a)];
      if (cache) {
        const auto it = cache->factors.find(FactorCache::key(a, en.node));
        if (it != cache->factors.end() && it->second.size() == count) {
          factors_.insert(factors_.end(), it->second.begin(), it->second.end());
          continue;
        }
      }
      factors_.resize(factors_.size() + count);
      work.entries.push_back(k);
      work.owners.push_back(a);
    }
  }
  return work;
}

float System::leaf_factor(const Entry& en, uint32_t a, uint32_t leaf, const Scene* scene) const {
  // At the leaf's own quadrature, as its own links: at each point the links of the leaf and of
  // its ancestors tile the hemisphere, so their sum is exact there. A partly occluded link
  // sends a ray from each point to one of the source's points.
  const auto targets = e_.points(cell_of(en.node));
  double sum = 0, w = 0;
  uint32_t rays = 0, arrived = 0;
  uint32_t j = rank_[leaf];
  for (const Point& x : e_.points(leaf)) {
    const Vec3 n = Elements::facing(x.n, side_of(a));
    const double f = node_form_factor(e_, x.p, n, en.node);
    sum += x.weight * f;
    w += x.weight;
    if (!(f > 0) || !en.partial || !scene) continue;
    for (size_t t = 0; t < targets.size(); ++t, ++j) {
      const Point& y = targets[j % targets.size()];
      if (!(dot(y.p - x.p, n) > 0) ||
          !(dot(x.p - y.p, Elements::facing(y.n, side_of(en.node))) > 0))
        continue;
      ++rays;
      arrived += mutually_visible(*scene, x, y);
      ++j;
      break;
    }
  }
  const float v = rays ? float(arrived) / float(rays) : en.visibility;
  return float(w > 0 ? sum / w : 0) * v;
}

void System::record_computed(const ExactWork& work, FactorCache* cache) {
  computed_ = 0;
  for (size_t i = 0; i < work.entries.size(); ++i) {
    const Entry& en = entries_[work.entries[i]];
    const uint32_t count = count_[cell_of(work.owners[i])];
    computed_ += count;
    if (cache)
      cache->factors[FactorCache::key(work.owners[i], en.node)].assign(
          factors_.begin() + en.factors, factors_.begin() + en.factors + count);
  }
}

void System::compute_factors(float exact, const Scene* scene, FactorCache* cache) {
  const ExactWork work = place_exact_factors(exact, cache);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, work.entries.size(), 1), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Entry& en = entries_[work.entries[i]];
      const uint32_t a = work.owners[i], c = cell_of(a);
      for (uint32_t k = 0; k < count_[c]; ++k)
        factors_[en.factors + k] = leaf_factor(en, a, leaves_[first_[c] + k], scene);
    }
  });
  record_computed(work, cache);
}

double System::exitant_power() const {
  double sum = 0;
  for (uint32_t c : leaves_)
    for (uint32_t side = 0; side < 2; ++side)
      sum += area_[node_of(c, side)] * channel_mean(b_[node_of(c, side)]);
  return sum;
}

std::vector<double> System::brightness() const {
  std::vector<double> out(b_.size());
  for (size_t i = 0; i < b_.size(); ++i) out[i] = channel_mean(b_[i]);
  return out;
}

void System::start_from(const std::vector<Color>& b) {
  if (b.size() != b_.size())
    throw std::invalid_argument("radiosity: start_from needs one B per node");
  b_ = b;
  u_.assign(b_.size(), Color());
}

Gathered System::gather(uint32_t leaf) const {
  Gathered g{Color(), Color(), 0};
  for (int64_t a = leaf; a >= 0; a = parent_[size_t(a)])
    for (const Entry& en : entries(uint32_t(a))) {
      const float f = factor(en, uint32_t(a), leaf);
      g.full += shot(en.node) * f;
      g.direct += e_.emission(en.node) * f;
      g.covered += f;
    }
  g.full = vmax(g.full, Color());
  g.direct = vmax(g.direct, Color());
  return g;
}

/// One solve: the three solvers and their bookkeeping.
struct SolverRun {
  System& s;
  const SolveOptions& o;
  const Elements& e;
  Timer timer;
  Progress progress;
  std::vector<Iteration> history;

  SolverRun(System& sys, const SolveOptions& opt)
      : s(sys), o(opt), e(sys.e_), progress(opt.label, 1.0, opt.quiet) {}

  /// Records an iteration; true when the solver should stop.
  bool record(uint32_t it, double unshot) {
    const double phi = s.emitted_;
    const double residual = phi > 0 ? unshot / phi : 0.0;
    history.push_back({it, residual, unshot, timer.seconds()});
    char label[160];
    std::snprintf(label, sizeof label, "%s %s: iteration %u, residual %.3g, unshot %.3g W",
                  o.label.c_str(), std::string(solver_name(o.solver)).c_str(), it, residual,
                  unshot);
    progress.set_label(label);
    const double f =
        residual > 0 ? std::log(std::max(residual, o.tolerance)) / std::log(o.tolerance) : 1.0;
    progress.set_fraction(std::clamp(f, 0.0, 1.0));
    return residual <= o.tolerance || it >= o.max_iterations ||
           (o.time_budget > 0 && timer.seconds() >= o.time_budget);
  }

  /// The linear part of the irradiance node n's links without exact factors bring.
  Linear linear_part(uint32_t n) const {
    Linear lin;
    const Vec3 at = e.cells()[cell_of(n)].centroid;
    for (uint32_t k = s.exact_end_[n]; k < s.begin_[n + 1]; ++k) {
      const System::Entry& en = s.entries_[k];
      lin.add(en.gather, en.grad, at, s.b_[en.node]);
    }
    return lin;
  }

  /// The exact per-leaf parts of the links of a leaf's ancestors.
  Color exact_part(uint32_t leaf) const {
    Color h;
    for (int64_t a = s.parent_[leaf]; a >= 0; a = s.parent_[size_t(a)])
      for (uint32_t k = s.begin_[size_t(a)]; k < s.exact_end_[size_t(a)]; ++k)
        h += s.b_[s.entries_[k].node] * s.factor(s.entries_[k], uint32_t(a), leaf);
    return h;
  }

  /// Pulls the radiosity of every internal node up from its children.
  void pull() {
    for (uint32_t c = 0; c < e.cells().size(); ++c) {
      const Cell& cell = e.cells()[c];
      if (cell.leaf()) continue;
      for (uint32_t side = 0; side < 2; ++side) {
        Color sum;
        for (int32_t ch : cell.child) {
          const uint32_t cn = node_of(uint32_t(ch), side);
          sum += s.b_[cn] * float(s.area_[cn]);
        }
        s.b_[node_of(c, side)] = sum / float(cell.area);
      }
    }
  }

  /// Jacobi's push: the linear irradiance of the ancestors' links goes down, each leaf takes
  /// its value at its centroid plus the exact parts; new radiosities go to `next`.
  void push(uint32_t n, Linear down, const std::vector<Linear>& lin, std::vector<Color>& next,
            double& change) const {
    down.add(lin[n]);
    const Cell& c = e.cells()[cell_of(n)];
    if (c.leaf()) {
      const Color h = vmax(down.at(c.centroid) + exact_part(n), Color());
      next[n] = s.emission_[n] + s.rho_[n] * h;
      change += s.area_[n] * channel_mean(vabs(next[n] - s.b_[n]));
      return;
    }
    for (int32_t ch : c.child) push(node_of(uint32_t(ch), side_of(n)), down, lin, next, change);
  }

  void jacobi() {
    const size_t n = s.nodes();
    std::vector<Linear> lin(n);
    std::vector<Color> next(n);
    std::vector<uint32_t> roots;
    for (uint32_t r : e.roots()) roots.push_back(node_of(r, 0)), roots.push_back(node_of(r, 1));
    std::vector<double> change(roots.size());
    for (uint32_t it = 1;; ++it) {
      before = s.b_;
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 512), [&](const auto& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) lin[i] = linear_part(uint32_t(i));
      });
      tbb::parallel_for(tbb::blocked_range<size_t>(0, roots.size(), 1), [&](const auto& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          change[i] = 0;
          push(roots[i], Linear(), lin, next, change[i]);
        }
      });
      double total = 0;
      for (double c : change) total += c;
      for (uint32_t leaf_cell : s.leaves_)
        for (uint32_t side = 0; side < 2; ++side)
          s.b_[node_of(leaf_cell, side)] = next[node_of(leaf_cell, side)];
      pull();
      if (record(it, total)) break;
    }
    extrapolate();
  }

  /// When a gathering solver stops above its tolerance (an iteration or time budget), the
  /// rest of the geometric series it was summing: each leaf's last step times r / (1 - r), r
  /// the ratio of the last two residuals (the iteration's spectral radius, asymptotically;
  /// exact in a uniform furnace). Shooting's counterpart is the ambient term.
  std::vector<Color> before;  // B before the last iteration
  void extrapolate() {
    s.tail_rate_ = 0;
    if (history.size() < 2 || history.back().residual <= o.tolerance) return;
    const double rate = history.back().residual / history[history.size() - 2].residual;
    if (!(rate > 0 && rate < 1)) return;
    const float k = float(rate / (1 - rate));
    for (uint32_t leaf_cell : s.leaves_)
      for (uint32_t side = 0; side < 2; ++side) {
        const uint32_t leaf = node_of(leaf_cell, side);
        s.b_[leaf] = vmax(s.b_[leaf] + (s.b_[leaf] - before[leaf]) * k, Color());
      }
    pull();
    s.tail_rate_ = rate;
  }

  /// Gauss-Seidel's visit: gather with the latest radiosities, leaves updated at once.
  void seidel_visit(uint32_t n, Linear down, double& change) {
    down.add(linear_part(n));
    const Cell& c = e.cells()[cell_of(n)];
    if (c.leaf()) {
      const Color h = vmax(down.at(c.centroid) + exact_part(n), Color());
      const Color b = s.emission_[n] + s.rho_[n] * h;
      change += s.area_[n] * channel_mean(vabs(b - s.b_[n]));
      s.b_[n] = b;
      return;
    }
    Color sum;
    for (int32_t ch : c.child) {
      const uint32_t cn = node_of(uint32_t(ch), side_of(n));
      seidel_visit(cn, down, change);
      sum += s.b_[cn] * float(s.area_[cn]);
    }
    s.b_[n] = sum / float(s.area_[n]);
  }

  void gauss_seidel() {
    for (uint32_t it = 1;; ++it) {
      before = s.b_;
      double change = 0;
      for (uint32_t r : e.roots())
        for (uint32_t side = 0; side < 2; ++side) seidel_visit(node_of(r, side), Linear(), change);
      if (record(it, change)) break;
    }
    extrapolate();
  }

  // ---- shooting
  struct HeapEntry {
    double power;
    uint32_t node, version;
    bool operator<(const HeapEntry& o) const {
      return power < o.power || (power == o.power && node > o.node);
    }
  };
  std::vector<double> send;     // by node: what its unshot radiosity delivers, A f summed
  std::vector<Color> send_rho;  // the same times the receivers' reflectance: the residual's
  std::vector<uint32_t> version;
  std::vector<double> power;  // by node: channel_mean(U send_rho), its share of the residual
  std::priority_queue<HeapEntry> heap;
  // B and U accumulate in double: a patch receives one increment per shot of every source
  // that sees it, tens of thousands of them, whose float rounding would add up to a residual
  // far above the tolerance (measured 3e-5 of the emitted power in float).
  std::vector<Rgb64> bd, ud;

  void touch(uint32_t n) {
    power[n] = ud[n].mean_times(send_rho[n]);
    heap.push({power[n], n, ++version[n]});
  }

  /// Adds d to node n's radiosity and unshot radiosity (nodes without links never shoot).
  void add(uint32_t n, const Rgb64& d) {
    bd[n] += d;
    if (send[n] <= 0) return;
    ud[n] += d;
    touch(n);
  }

  /// Delivers unshot radiosity u through entry `en` (of the shooter) to node n's subtree, n
  /// being the entry's receiver or below it: each leaf receives u times its form factor.
  /// Returns the sum of A dB over the subtree's leaves.
  Rgb64 deliver(uint32_t n, const Rgb64& u, const System::Entry& en, uint32_t receiver) {
    const Cell& c = e.cells()[cell_of(n)];
    if (c.leaf()) {
      float f;
      if (en.shoot_factors != System::kNone)
        f = s.factors_[en.shoot_factors + s.rank_[cell_of(n)] - s.first_[cell_of(receiver)]];
      else
        f = en.shoot + dot(en.shoot_grad, c.centroid - e.cells()[cell_of(receiver)].centroid);
      const Rgb64 db = u.times(s.rho_[n], f);
      add(n, db);
      return db.scaled(s.area_[n]);
    }
    Rgb64 sum;
    for (int32_t ch : c.child) sum += deliver(node_of(uint32_t(ch), side_of(n)), u, en, receiver);
    add(n, sum.scaled(1 / s.area_[n]));
    return sum;
  }

  void shoot(uint32_t n) {
    const Rgb64 un = ud[n];
    ud[n] = Rgb64();
    touch(n);
    for (const System::Entry& en : s.entries(n)) {
      const Rgb64 sum = deliver(en.node, un, en, en.node);
      for (int32_t a = s.parent_[en.node]; a >= 0; a = s.parent_[size_t(a)])
        add(uint32_t(a), sum.scaled(1 / s.area_[size_t(a)]));
    }
  }

  /// What one unit of unshot radiosity of node n delivers: sum of A f (and with rho).
  void delivery(uint32_t n) {
    for (const System::Entry& en : s.entries(n)) {
      const uint32_t r = en.node, c = cell_of(r);
      if (en.shoot_factors == System::kNone) {
        send[n] += en.shoot * s.area_[r];
        send_rho[n] += s.rho_[r] * float(en.shoot * s.area_[r]);
        continue;
      }
      for (uint32_t k = 0; k < s.count_[c]; ++k) {
        const uint32_t leaf = node_of(s.leaves_[s.first_[c] + k], side_of(r));
        const double w = double(s.factors_[en.shoot_factors + k]) * s.area_[leaf];
        send[n] += w;
        send_rho[n] += s.rho_[leaf] * float(w);
      }
    }
  }

  void shooting() {
    const size_t n = s.nodes();
    send.assign(n, 0);
    send_rho.assign(n, Color());
    version.assign(n, 0);
    power.assign(n, 0);
    uint32_t shooters = 0;
    for (uint32_t i = 0; i < n; ++i) {
      delivery(i);
      shooters += send[i] > 0;
    }
    bd.assign(n, Rgb64());
    ud.assign(n, Rgb64());
    for (uint32_t c = 0; c < e.cells().size(); ++c)  // all of E unshot at first
      if (e.cells()[c].leaf())
        for (uint32_t side = 0; side < 2; ++side) {
          const uint32_t leaf = node_of(c, side);
          const Rgb64 d(s.emission_[leaf]);
          add(leaf, d);
          for (int32_t a = s.parent_[leaf]; a >= 0; a = s.parent_[size_t(a)])
            add(uint32_t(a), d.scaled(s.area_[leaf] / s.area_[size_t(a)]));
        }
    for (uint32_t it = 1;; ++it) {
      for (uint32_t shot = 0; shot < shooters && !heap.empty();) {
        const HeapEntry top = heap.top();
        heap.pop();
        if (top.version != version[top.node]) continue;  // superseded
        if (!(top.power > 0)) break;
        shoot(top.node);
        ++shot;
      }
      double unshot = 0;
      for (uint32_t i = 0; i < n; ++i) unshot += power[i];
      if (record(it, unshot) || !(unshot > 0)) break;
    }
    for (size_t i = 0; i < n; ++i) s.b_[i] = bd[i].color(), s.u_[i] = ud[i].color();
    ambient();
  }

  /// Cohen et al.'s ambient term: the unshot power spread over the receiving area, times the
  /// interreflection factor 1 / (1 - mean reflectance).
  void ambient() {
    Color unshot_power, rho_area;
    double area = 0;
    for (uint32_t i = 0; i < s.nodes(); ++i) unshot_power += s.u_[i] * float(send[i]);
    for (uint32_t leaf_cell : s.leaves_)
      for (uint32_t side = 0; side < 2; ++side) {
        const uint32_t leaf = node_of(leaf_cell, side);
        if (!(s.gather(leaf).covered > 0)) continue;
        area += s.area_[leaf];
        rho_area += s.rho_[leaf] * float(s.area_[leaf]);
      }
    if (!(area > 0)) return;
    const Color rho = rho_area / float(area);
    for (int k = 0; k < 3; ++k)
      s.ambient_[k] = float(unshot_power[k] / area / (1 - std::min(rho[k], 0.999f)));
  }

  std::vector<Iteration> run() {
    s.ambient_ = Color();
    s.tail_rate_ = 0;
    if (!(s.emitted_ > 0)) {  // nothing emits: B = 0 is the solution
      s.b_.assign(s.nodes(), Color());
      s.u_.assign(s.nodes(), Color());
      history.push_back({0, 0, 0, 0});
    } else if (o.solver == SolverKind::Jacobi) {
      jacobi();
    } else if (o.solver == SolverKind::GaussSeidel) {
      gauss_seidel();
    } else {
      shooting();
    }
    progress.finish();
    return history;
  }
};

std::vector<Iteration> System::solve(const SolveOptions& options) {
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance))
    throw std::invalid_argument("radiosity tolerance must be positive");
  if (options.max_iterations < 1) throw std::invalid_argument("radiosity iterations must be >= 1");
  return SolverRun(*this, options).run();
}

}  // namespace caustic::radiosity
