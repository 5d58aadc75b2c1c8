// Links: which nodes exchange light, with their form factors. The full matrix links every
// pair of leaves (n^2 / 2 pairs for n leaf nodes). Hierarchical radiosity (Hanrahan, Salzman
// and Aupperle 1991) starts from the pairs of chart roots and splits a link, recursively, while
// it carries more than a fraction of the emitted power (the BF oracle: form factor times the
// source's radiosity times the receiver's area; partly occluded links count four times), always
// the larger of its two cells. Every pair of leaves is then covered by exactly one link between
// an ancestor-or-self of each. See docs/radiosity.md.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene.h"
#include "radiosity/elements.h"
#include "radiosity/form_factor.h"

namespace caustic::radiosity {

struct Link {
  uint32_t p = 0, q = 0;
  float f_pq = 0, f_qp = 0;  // p gathers f_pq B_q, q gathers f_qp B_p (means over them)
  Vec3 g_pq, g_qp;           // their gradients over p and q (LinkEstimate)
  float visibility = 0;      // fraction of the link's shadow rays that arrived
  bool partial = false;
};

/// What building or refining links cost.
struct LinkCounts {
  uint64_t pairs = 0;        // node pairs whose form factors were estimated
  uint64_t rays = 0;         // shadow rays traced for them
  uint64_t evaluations = 0;  // point-to-node form factors evaluated
};

/// Every pair of leaf nodes that may interact and has a non-zero form factor.
std::vector<Link> full_matrix_links(const Scene& scene, const Elements& e, LinkCounts& counts);

/// The BF oracle's setting: a link is split while max(f_pq A_p b_q, f_qp A_q b_p) exceeds
/// `threshold` watts (x4 when partly occluded), where b is a node's mean radiosity.
struct Oracle {
  double threshold = 0;
  const std::vector<double>* brightness = nullptr;  // by node, W/m^2 (mean of R, G, B)
  double power(const Elements& e, const Link& l) const;
  bool split(const Elements& e, const Link& l) const;
};

/// Hierarchical links from pairs of chart roots (nodes of both sides, in Elements::roots()
/// order: 2 r + side), refined by the oracle. A pair is linked once light has reached one of
/// its roots: `was_lit[i]` says root i had light at an earlier call (its pairs are linked
/// already), `lit[i]` that it has now; so surfaces no light reaches (the inside of a closed
/// box) cost nothing.
std::vector<Link> link_lit_roots(const Scene& scene, const Elements& e, const Oracle& oracle,
                                 const std::vector<uint8_t>& was_lit,
                                 const std::vector<uint8_t>& lit, LinkCounts& counts);

/// Splits the links the oracle now rejects (after the radiosities changed); keeps the others.
/// Returns the new set and sets `changed` to the number of links split.
std::vector<Link> refine_links(const Scene& scene, const Elements& e,
                               const std::vector<Link>& links, const Oracle& oracle,
                               LinkCounts& counts, uint64_t& changed);

}  // namespace caustic::radiosity
