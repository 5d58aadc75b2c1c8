// Links of the full matrix and of hierarchical radiosity (see radiosity/links.h).
#include "radiosity/links.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <atomic>

namespace caustic::radiosity {

namespace {

struct Counter {
  std::atomic<uint64_t> pairs{0}, rays{0}, evaluations{0};
  void add(const LinkEstimate& est, const Elements& e, uint32_t p, uint32_t q) {
    ++pairs;
    rays += est.rays;
    evaluations += e.points(cell_of(p)).size() + e.points(cell_of(q)).size();
  }
  void into(LinkCounts& c) const {
    c.pairs += pairs.load();
    c.rays += rays.load();
    c.evaluations += evaluations.load();
  }
};

Link make_link(uint32_t p, uint32_t q, const LinkEstimate& est) {
  return {p, q, est.f_pq, est.f_qp, est.g_pq, est.g_qp, est.visibility, est.partial};
}

/// The recursion of hierarchical refinement below one link.
struct Refiner {
  const Scene& scene;
  const Elements& e;
  const Oracle& oracle;
  Counter& counter;

  void refine(uint32_t p, uint32_t q, std::vector<Link>& out) const {
    const LinkEstimate est = estimate_link(scene, e, p, q);
    counter.add(est, e, p, q);
    if (!est.empty()) {
      descend(make_link(p, q, est), out);
      return;
    }
    // Every ray was blocked, but the cells face each other: their parts may still see each
    // other past the occluder, so the pair is split while it would carry more than the
    // oracle's threshold unoccluded, and dropped below it.
    if (!est.facing) return;
    Link open = make_link(p, q, est);
    open.f_pq = est.open_pq;
    open.f_qp = est.open_qp;
    open.partial = false;
    if (oracle.split(e, open)) split(open, out);
  }

  /// Replaces `l` by the links of the larger cell's children (a curved cell's self-link by its
  /// children's links with each other and themselves).
  void split(const Link& l, std::vector<Link>& out) const {
    const Cell& a = e.cells()[cell_of(l.p)];
    const Cell& b = e.cells()[cell_of(l.q)];
    if (l.p == l.q) {
      const uint32_t s = side_of(l.p);
      const uint32_t c0 = node_of(uint32_t(a.child[0]), s), c1 = node_of(uint32_t(a.child[1]), s);
      for (auto [x, y] : {std::pair{c0, c1}, std::pair{c0, c0}, std::pair{c1, c1}})
        if (may_interact(e, x, y)) refine(x, y, out);
      return;
    }
    const bool split_p = !a.leaf() && (b.leaf() || a.area >= b.area);
    const uint32_t keep = split_p ? l.q : l.p, cut = split_p ? l.p : l.q;
    const Cell& s = split_p ? a : b;
    for (int32_t child : s.child) {
      const uint32_t c = node_of(uint32_t(child), side_of(cut));
      if (may_interact(e, c, keep)) split_p ? refine(c, keep, out) : refine(keep, c, out);
    }
  }

  /// Keeps `l` if the oracle accepts it, else splits it.
  void descend(const Link& l, std::vector<Link>& out) const {
    if (oracle.split(e, l))
      split(l, out);
    else
      out.push_back(l);
  }
};

/// Runs `make(i, out)` for i in [0, n) in parallel and concatenates the outputs in order.
template <typename Make>
std::vector<Link> gather_in_order(size_t n, Make make) {
  std::vector<std::vector<Link>> parts(n);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, n, 1),
      [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) make(i, parts[i]);
      },
      tbb::simple_partitioner());
  size_t total = 0;
  for (const auto& p : parts) total += p.size();
  std::vector<Link> out;
  out.reserve(total);
  for (auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

}  // namespace

double Oracle::power(const Elements& e, const Link& l) const {
  const std::vector<double>& b = *brightness;
  const double ap = e.cells()[cell_of(l.p)].area, aq = e.cells()[cell_of(l.q)].area;
  const double w = std::max(double(l.f_pq) * ap * b[l.q], double(l.f_qp) * aq * b[l.p]);
  return l.partial ? 4 * w : w;
}

bool Oracle::split(const Elements& e, const Link& l) const {
  const Cell& a = e.cells()[cell_of(l.p)];
  const Cell& b = e.cells()[cell_of(l.q)];
  if (a.leaf() && b.leaf()) return false;
  return power(e, l) > threshold;
}

std::vector<Link> full_matrix_links(const Scene& scene, const Elements& e, LinkCounts& counts) {
  std::vector<uint32_t> leaves;
  for (uint32_t c = 0; c < e.cells().size(); ++c)
    if (e.cells()[c].leaf()) leaves.push_back(node_of(c, 0)), leaves.push_back(node_of(c, 1));
  Counter counter;
  std::vector<Link> links = gather_in_order(leaves.size(), [&](size_t i, std::vector<Link>& out) {
    for (size_t j = i + 1; j < leaves.size(); ++j) {
      const uint32_t p = leaves[i], q = leaves[j];
      if (!may_interact(e, p, q)) continue;
      const LinkEstimate est = estimate_link(scene, e, p, q);
      counter.add(est, e, p, q);
      if (!est.empty()) out.push_back(make_link(p, q, est));
    }
  });
  counter.into(counts);
  return links;
}

std::vector<Link> link_lit_roots(const Scene& scene, const Elements& e, const Oracle& oracle,
                                 const std::vector<uint8_t>& was_lit,
                                 const std::vector<uint8_t>& lit, LinkCounts& counts) {
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  std::vector<uint32_t> roots;
  for (uint32_t r : e.roots()) roots.push_back(node_of(r, 0)), roots.push_back(node_of(r, 1));
  for (size_t i = 0; i < roots.size(); ++i)
    for (size_t j = i; j < roots.size(); ++j) {
      const bool now = (lit[i] && !was_lit[i]) || (lit[j] && !was_lit[j]);
      if (now && !was_lit[i] && !was_lit[j] && may_interact(e, roots[i], roots[j]))
        pairs.emplace_back(roots[i], roots[j]);
    }
  Counter counter;
  const Refiner refiner{scene, e, oracle, counter};
  std::vector<Link> links = gather_in_order(pairs.size(), [&](size_t i, std::vector<Link>& out) {
    refiner.refine(pairs[i].first, pairs[i].second, out);
  });
  counter.into(counts);
  return links;
}

std::vector<Link> refine_links(const Scene& scene, const Elements& e,
                               const std::vector<Link>& links, const Oracle& oracle,
                               LinkCounts& counts, uint64_t& changed) {
  Counter counter;
  std::atomic<uint64_t> split{0};
  const Refiner refiner{scene, e, oracle, counter};
  constexpr size_t kChunk = 256;
  const size_t chunks = (links.size() + kChunk - 1) / kChunk;
  std::vector<Link> out = gather_in_order(chunks, [&](size_t c, std::vector<Link>& part) {
    for (size_t i = c * kChunk; i < std::min(links.size(), (c + 1) * kChunk); ++i) {
      if (oracle.split(e, links[i])) ++split;
      refiner.descend(links[i], part);
    }
  });
  counter.into(counts);
  changed = split.load();
  return out;
}

}  // namespace caustic::radiosity
