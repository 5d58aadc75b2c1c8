// Form factors by point-to-patch integration with ray-cast visibility. From a point, the
// unoccluded form factor of a polygon is exact (Lambert's contour integral of the projected
// solid angle, after clipping the polygon to the point's upper hemisphere); a node's form
// factor is the area-weighted mean over its quadrature points, each multiplied by the fraction
// of shadow rays from it to the other node's points that arrive. At a point the polygons of a
// closed, unoccluded room tile the hemisphere, so such a room's form factors sum to 1 exactly.
// See docs/radiosity.md.
#pragma once

#include <cstdint>
#include <span>

#include "core/scene.h"
#include "radiosity/elements.h"

namespace caustic::radiosity {

/// Unoccluded form factor from a differential area at x (unit normal n) to a convex planar
/// polygon: its projected solid angle over pi. The part below x's horizon is clipped off;
/// the polygon's side does not matter. 0 for a degenerate polygon. In [0, 1].
double polygon_form_factor(Vec3 x, Vec3 n, std::span<const Vec3> polygon);

/// Unoccluded form factor from x (normal n) to the pieces of a node whose emitting side
/// faces x (pieces seen from behind, or with x in their plane, count 0).
double node_form_factor(const Elements& e, Vec3 x, Vec3 n, uint32_t node);

/// Whether a straight segment joins the two surface points without hitting anything, the ends
/// moved off their surfaces toward each other as every shadow ray's ends are.
bool mutually_visible(const Scene& scene, const Point& a, const Point& b);

/// A link's form factors: p gathers f_pq B_q from q, q gathers f_qp B_p from p; visibility
/// included.
struct LinkEstimate {
  float f_pq = 0, f_qp = 0;
  /// How the form factor varies over each receiver: f_pq + g_pq . (x - centroid of p) at x on
  /// p (weighted least squares over p's quadrature points, visibility included), and likewise
  /// for q.
  Vec3 g_pq, g_qp;
  float visibility = 0;            // fraction of the shadow rays that arrived (1 without any ray)
  uint32_t rays = 0;               // shadow rays traced
  bool partial = false;            // some rays arrived and some did not
  bool facing = false;             // some unoccluded form factor was not zero
  float open_pq = 0, open_qp = 0;  // the means without visibility (unoccluded)
  bool empty() const { return !(f_pq > 0) && !(f_qp > 0); }
};

/// Estimates the link between nodes p and q: for each quadrature point of p, the exact
/// unoccluded form factor of q's pieces times the fraction of the rays from that point to
/// q's points that arrive; the rays pair p's and q's points cyclically (max(|P|, |Q|) rays)
/// and serve both directions.
LinkEstimate estimate_link(const Scene& scene, const Elements& e, uint32_t p, uint32_t q);

/// Whether nodes p and q can exchange light at all: different surfaces, each in front of the
/// other's plane (planar cells), not the two sides of one cell, not one planar chart.
bool may_interact(const Elements& e, uint32_t p, uint32_t q);

}  // namespace caustic::radiosity
