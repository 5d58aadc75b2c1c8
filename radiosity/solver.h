// The radiosity system B = E + rho H on the nodes of the cell trees, H gathered over links, and
// its three solvers:
//  - jacobi: every leaf gathers from the previous iterate;
//  - gauss-seidel: the trees are visited in order and each leaf takes its new value at once;
//  - shooting: Southwell relaxation, i.e. progressive refinement (Cohen, Chen, Wallace and
//    Greenberg 1988): the node with the most unshot power shoots it through its links, an
//    iteration being as many shots as there are nodes with links; the ambient term estimates
//    what is still unshot, for display.
// A link between cells a and q brings a's leaves the irradiance f B_q. Hanrahan, Salzman and
// Aupperle push f, the mean over a, down to every leaf of a alike; here a leaf takes the
// link's form factor where it is: the mean plus the link's gradient over a times the leaf's
// offset from a's centroid, or, when a is large against its distance from q (the form factor
// then varies too much across a for a plane to follow it), the exact unoccluded form factor at
// the leaf's own points times the visibility (rays from the leaf when the link is partly
// occluded). So the links of a leaf and of its ancestors tile its hemisphere (exactly, in an
// unoccluded room) and the irradiance varies smoothly inside big cells. Radiosities are pulled
// up as area-weighted means, so a source node shines with the mean of its leaves. The residual
// is the area-weighted L1 norm of E + rho H(B) - B (Southwell's unshot radiosity) over the
// emitted power; the unshot energy is that norm in watts. See docs/radiosity.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "radiosity/elements.h"
#include "radiosity/links.h"

namespace caustic::radiosity {

enum class SolverKind { Jacobi, GaussSeidel, Shooting };
SolverKind parse_solver(std::string_view name);  // throws std::invalid_argument
std::string_view solver_name(SolverKind s);

/// One iteration's figures.
struct Iteration {
  uint32_t iteration = 0;
  double residual = 0;  // ||E + rho H(B) - B||_(A,1) / emitted power
  double unshot = 0;    // the same norm in watts
  double seconds = 0;   // since the solver started
};

struct SolveOptions {
  SolverKind solver = SolverKind::Jacobi;
  double tolerance = 1e-4;  // stop when the residual is at most this
  uint32_t max_iterations = 1000;
  double time_budget = 0;  // seconds; 0 = none
  bool quiet = false;
  std::string label = "radiosity";  // the progress bar's
};

/// What arrives at a leaf.
struct Gathered {
  Color full;      // irradiance from every source, W/m^2
  Color direct;    // the part emitted by the sources themselves (E, not their reflection)
  double covered;  // sum of the form factors: the share of the hemisphere patches fill
};

/// Exact per-leaf form factors that earlier systems of the same elements computed, by link
/// direction (receiver node, source node): hierarchical refinement keeps most links from one
/// pass to the next, so each pass computes only the factors of its new links.
struct FactorCache {
  static uint64_t key(uint32_t receiver, uint32_t source) {
    return uint64_t(receiver) << 32 | source;
  }
  std::unordered_map<uint64_t, std::vector<float>> factors;
};

/// The nodes' data and the links as adjacency lists.
class System {
 public:
  /// `injected`: per cell, the exitance its front and back reflect of the lights that are no
  /// patches (point, spot, directional lights); empty: none. A link's per-leaf form factors
  /// are evaluated exactly when its receiver's radius exceeds `exact` times its distance from
  /// the source (0: always); `scene` (may be null: the link's visibility then) traces the rays
  /// of partly occluded ones. `cache` (may be null) supplies and keeps the per-leaf factors.
  System(const Elements& e, const std::vector<Link>& links,
         const std::vector<std::array<Color, 2>>& injected = {}, float exact = 0,
         const Scene* scene = nullptr, FactorCache* cache = nullptr);

  struct Entry {
    uint32_t node;          // the other end of the link
    float gather;           // this node gathers gather x B[node] (mean over this node)
    float shoot;            // the other node gathers shoot x B[this] (mean over it)
    Vec3 grad, shoot_grad;  // the two form factors' gradients over their receivers
    float visibility;       // the link's
    bool partial;
    uint32_t factors;        // exact per-leaf form factors of this node's leaves (kNone: none)
    uint32_t shoot_factors;  // ... of the other node's leaves
  };
  static constexpr uint32_t kNone = UINT32_MAX;
  std::span<const Entry> entries(uint32_t node) const {
    return {entries_.data() + begin_[node], begin_[node + 1] - begin_[node]};
  }
  const Elements& elements() const { return e_; }
  /// The leaf cells, in rank order (each has nodes node_of(c, 0) and node_of(c, 1)).
  std::span<const uint32_t> leaf_cells() const { return leaves_; }
  size_t nodes() const { return area_.size(); }
  double area(uint32_t n) const { return area_[n]; }
  Color reflectance(uint32_t n) const { return rho_[n]; }
  Color emission(uint32_t n) const { return emission_[n]; }  // incl. injected
  /// The radiosity the solution holds.
  const std::vector<Color>& radiosity() const { return b_; }
  /// Radiosity each node has sent through its links: B, less the unshot part (shooting).
  Color shot(uint32_t n) const { return b_[n] - u_[n]; }
  /// Mean radiosity (R, G, B) by node, for the refinement oracle.
  std::vector<double> brightness() const;
  double emitted_power() const { return emitted_; }  // sum of A E over leaves (mean of R, G, B)
  /// Sum of A B over leaves (mean of R, G, B): the power the patches send out, emitted and
  /// reflected.
  double exitant_power() const;
  /// Irradiance of what shooting left unshot, spread evenly (Cohen et al.'s ambient term).
  Color ambient() const { return ambient_; }
  /// The rate at which Jacobi or Gauss-Seidel extrapolated the rest of its series when it
  /// stopped above the tolerance (0: it did not).
  double tail_rate() const { return tail_rate_; }
  /// Exact per-leaf form factors stored, and how many of them this system computed (the rest
  /// came from the cache).
  size_t leaf_factors() const { return factors_.size(); }
  size_t leaf_factors_computed() const { return computed_; }
  /// Replaces B by an earlier solution's (of the same nodes), to start from it.
  void start_from(const std::vector<Color>& b);

  /// The form factor that entry `en` of node a gives leaf node `leaf` (a or a descendant).
  float factor(const Entry& en, uint32_t a, uint32_t leaf) const {
    if (en.factors != kNone)
      return factors_[en.factors + rank_[cell_of(leaf)] - first_[cell_of(a)]];
    return en.gather +
           dot(en.grad, e_.cells()[cell_of(leaf)].centroid - e_.cells()[cell_of(a)].centroid);
  }
  /// What reaches leaf node `leaf` from the radiosity its sources have shot (all of B for the
  /// gathering solvers).
  Gathered gather(uint32_t leaf) const;

  /// Solves to the options' tolerance or budget; returns every iteration's figures.
  std::vector<Iteration> solve(const SolveOptions& options);

 private:
  friend struct SolverRun;
  void compute_factors(float exact, const Scene* scene, FactorCache* cache);
  /// The entries whose exact per-leaf factors are still to compute (the cache had the others),
  /// and the node each belongs to; every exact entry gets its place in factors_.
  struct ExactWork {
    std::vector<uint32_t> entries, owners;
  };
  ExactWork place_exact_factors(float exact, const FactorCache* cache);
  /// Entry en's exact form factor, visibility included, at `leaf`, a leaf of node a's cell.
  float leaf_factor(const Entry& en, uint32_t a, uint32_t leaf, const Scene* scene) const;
  /// Counts the factors computed and keeps them in the cache (may be null).
  void record_computed(const ExactWork& work, FactorCache* cache);

  const Elements& e_;
  std::vector<double> area_;
  std::vector<Color> rho_, emission_, b_, u_;
  std::vector<uint32_t> begin_, exact_end_;  // a node's entries; those with factors first
  std::vector<Entry> entries_;
  std::vector<float> factors_;
  std::vector<uint32_t> rank_, first_, count_;  // by cell: leaf rank, first leaf, leaves
  std::vector<uint32_t> leaves_;                // leaf cells in rank order
  std::vector<int32_t> parent_;                 // by node
  double emitted_ = 0;
  size_t computed_ = 0;
  Color ambient_;
  double tail_rate_ = 0;
};

}  // namespace caustic::radiosity
