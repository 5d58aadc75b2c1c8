// Form factors: Lambert's point-to-polygon formula and ray-cast visibility (see
// radiosity/form_factor.h).
#include "radiosity/form_factor.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace caustic::radiosity {

namespace {

constexpr size_t kMaxPoints = 16;  // quadrature points of a cell (elements.cpp makes <= 16)

/// The weighted least-squares gradient, in the cell's plane, of values v at the cell's points
/// around their weighted mean (zero when the points do not span the plane).
Vec3 plane_gradient(std::span<const Point> pts, size_t n, const std::array<double, kMaxPoints>& v,
                    double mean, const Cell& cell) {
  if (n < 3 || !(length(cell.normal) > 0)) return {};
  const Frame frame(cell.normal);
  double suu = 0, suv = 0, svv = 0, sfu = 0, sfv = 0;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 d = pts[i].p - cell.centroid;
    const double u = dot(d, frame.s), t = dot(d, frame.t), w = pts[i].weight;
    suu += w * u * u, suv += w * u * t, svv += w * t * t;
    sfu += w * (v[i] - mean) * u, sfv += w * (v[i] - mean) * t;
  }
  const double det = suu * svv - suv * suv;
  if (!(det > 1e-12 * (suu * svv)) || !(det > 0)) return {};
  const double gu = (sfu * svv - sfv * suv) / det, gv = (sfv * suu - sfu * suv) / det;
  const Vec3 g = frame.s * float(gu) + frame.t * float(gv);
  return is_finite(g) ? g : Vec3();
}

}  // namespace

double polygon_form_factor(Vec3 x, Vec3 n, std::span<const Vec3> polygon) {
  // Corners relative to x, clipped to the upper half-space dot(v, n) >= 0.
  std::array<Vec3d, 24> v;
  size_t k = 0;
  const Vec3d dn = to_double(n), dx = to_double(x);
  const size_t m = std::min<size_t>(polygon.size(), 16);
  for (size_t i = 0; i < m; ++i) {
    const Vec3d a = to_double(polygon[i]) - dx, b = to_double(polygon[(i + 1) % m]) - dx;
    const double da = dot(a, dn), db = dot(b, dn);
    if (da >= 0) v[k++] = a;
    if ((da >= 0) != (db >= 0)) v[k++] = a + (b - a) * (da / (da - db));
  }
  if (k < 3) return 0;
  double sum = 0;
  for (size_t i = 0; i < k; ++i) {
    const Vec3d a = v[i], b = v[(i + 1) % k];
    const Vec3d c = cross(a, b);
    const double l = std::sqrt(dot(c, c));
    if (!(l > 0)) continue;
    sum += std::atan2(l, dot(a, b)) * dot(c, dn) / l;
  }
  const double f = std::fabs(sum) / (2 * M_PI);
  return std::isfinite(f) ? std::min(f, 1.0) : 0.0;
}

double node_form_factor(const Elements& e, Vec3 x, Vec3 n, uint32_t node) {
  double f = 0;
  const uint32_t side = side_of(node);
  for (const Piece& pc : e.pieces(cell_of(node))) {
    // Seen from behind, or from its own plane: a point on a piece (a leaf of a curved cell or
    // of a cluster gathering from itself) would see it as its whole hemisphere by the contour
    // integral; it sees nothing of it. Heights under 1e-4 of the piece's size count as in the
    // plane (a neighbour on a curved mesh stands far higher: its curvature times its size).
    const float height = dot(x - pc.v[0], Elements::facing(pc.normal, side));
    if (!(height > 1e-4f * std::sqrt(float(pc.area)))) continue;
    f += polygon_form_factor(x, n, std::span(pc.v.data(), pc.count));
  }
  return std::min(f, 1.0);
}

bool mutually_visible(const Scene& scene, const Point& a, const Point& b) {
  const Vec3 o = offset_ray_origin(a.p, Vec3(a.error), a.n, b.p - a.p);
  const Vec3 t = offset_ray_origin(b.p, Vec3(b.error), b.n, o - b.p);
  const Vec3 d = t - o;
  const float len = length(d);
  if (!(len > 0)) return true;
  return !scene.occluded({o, d / len, len * (1 - 1e-4f)});
}

bool may_interact(const Elements& e, uint32_t p, uint32_t q) {
  const Cell& a = e.cells()[cell_of(p)];
  const Cell& b = e.cells()[cell_of(q)];
  if (cell_of(p) == cell_of(q)) return p == q && !a.planar;  // a curved cell sees itself
  // Each in front of the other's plane: some corner of the other's bounds on its facing side.
  auto in_front = [](const Cell& plane, uint32_t side, const Cell& other) {
    if (!plane.planar) return true;
    const Vec3 n = Elements::facing(plane.normal, side);
    const float eps = 1e-6f * (1 + length(plane.plane_point));
    for (int k = 0; k < 8; ++k) {
      const Vec3 c((k & 1) ? other.bounds.hi.x : other.bounds.lo.x,
                   (k & 2) ? other.bounds.hi.y : other.bounds.lo.y,
                   (k & 4) ? other.bounds.hi.z : other.bounds.lo.z);
      if (dot(c - plane.plane_point, n) > eps) return true;
    }
    return false;
  };
  return in_front(a, side_of(p), b) && in_front(b, side_of(q), a);
}

namespace {

/// A node's quadrature points (at most kMaxPoints of its cell's) and its side.
struct NodePoints {
  std::span<const Point> pts;
  size_t n = 0;  // points used
  uint32_t cell = 0, side = 0;
  Vec3 normal(size_t i) const { return Elements::facing(pts[i].n, side); }
};

NodePoints node_points(const Elements& e, uint32_t node) {
  const auto pts = e.points(cell_of(node));
  return {pts, std::min(pts.size(), kMaxPoints), cell_of(node), side_of(node)};
}

using PointFactors = std::array<double, kMaxPoints>;
using PointCounts = std::array<uint8_t, kMaxPoints>;

/// The unoccluded form factor of `node`'s pieces at each of the receiver's points (0 past n).
PointFactors point_form_factors(const Elements& e, const NodePoints& receiver, uint32_t node) {
  PointFactors f{};
  for (size_t i = 0; i < receiver.n; ++i)
    f[i] = node_form_factor(e, receiver.pts[i].p, receiver.normal(i), node);
  return f;
}

bool any_positive(const PointFactors& f) {
  return std::any_of(f.begin(), f.end(), [](double v) { return v > 0; });
}

/// The shadow rays of a link: per point the rays it sent and those that arrived, on each side,
/// and the rays traced and arrived in all.
struct RayTally {
  PointCounts seen_p{}, sent_p{}, seen_q{}, sent_q{};
  uint32_t arrived = 0, rays = 0;
};

/// Shadow rays: receiver point i with source point j, cyclically, both directions at once.
RayTally cast_shadow_rays(const Scene& scene, const NodePoints& P, const NodePoints& Q,
                          const PointFactors& fl, const PointFactors& gl) {
  RayTally t;
  const size_t rays = std::max(P.n, Q.n);
  auto faces = [&](size_t i, size_t j) {
    const Vec3 d = Q.pts[j].p - P.pts[i].p;
    return dot(d, P.normal(i)) > 0 && dot(d, Q.normal(j)) < 0;
  };
  for (size_t k = 0; k < rays; ++k) {
    // Receiver point i with the first source point from k that faces it (cyclically).
    const size_t i = k % P.n;
    size_t j = k % Q.n, tries = 0;
    while (tries < Q.n && !faces(i, j)) j = (j + 1) % Q.n, ++tries;
    if (tries == Q.n || (!(fl[i] > 0) && !(gl[j] > 0))) continue;
    const bool ok = mutually_visible(scene, P.pts[i], Q.pts[j]);
    ++t.rays;
    ++t.sent_p[i], ++t.sent_q[j];
    if (ok) ++t.seen_p[i], ++t.seen_q[j], ++t.arrived;
  }
  return t;
}

/// The weighted mean of the form factors at a receiver's points, without visibility.
float open_factor(const NodePoints& r, const PointFactors& f) {
  double sum = 0, w = 0;
  for (size_t i = 0; i < r.n; ++i) sum += r.pts[i].weight * f[i], w += r.pts[i].weight;
  return w > 0 ? float(sum / w) : 0.0f;
}

/// A receiver's form factor with visibility: its weighted mean and its gradient in the plane.
struct FittedFactor {
  float mean = 0;
  Vec3 gradient;
};

/// Each point's form factor times the fraction of its rays that arrived (`all`, the link's
/// fraction, for a point that sent none), fitted over the receiver's cell.
FittedFactor fitted_factor(const NodePoints& r, const PointFactors& f, const PointCounts& seen,
                           const PointCounts& sent, double all, const Cell& cell) {
  PointFactors v{};
  double sum = 0, w = 0;
  for (size_t i = 0; i < r.n; ++i) {
    v[i] = f[i] * (sent[i] ? double(seen[i]) / sent[i] : all);
    sum += r.pts[i].weight * v[i];
    w += r.pts[i].weight;
  }
  const double mean = w > 0 ? sum / w : 0.0;
  return {float(mean), plane_gradient(r.pts, r.n, v, mean, cell)};
}

}  // namespace

LinkEstimate estimate_link(const Scene& scene, const Elements& e, uint32_t p, uint32_t q) {
  LinkEstimate est;
  const NodePoints P = node_points(e, p), Q = node_points(e, q);
  const PointFactors fl = point_form_factors(e, P, q), gl = point_form_factors(e, Q, p);
  if (!any_positive(fl) && !any_positive(gl)) return est;
  est.facing = true;
  const RayTally tally = cast_shadow_rays(scene, P, Q, fl, gl);
  est.rays = tally.rays;
  // Points without a ray of their own take the link's fraction; a link without any ray that
  // could tell (its points all behind one another's horizons) counts as blocked and partial.
  const double all = est.rays ? double(tally.arrived) / est.rays : 0.0;
  est.visibility = float(all);
  est.partial = est.rays == 0 || (tally.arrived > 0 && tally.arrived < est.rays);
  est.open_pq = open_factor(P, fl);
  est.open_qp = open_factor(Q, gl);
  const FittedFactor fp = fitted_factor(P, fl, tally.seen_p, tally.sent_p, all, e.cells()[P.cell]);
  const FittedFactor fq = fitted_factor(Q, gl, tally.seen_q, tally.sent_q, all, e.cells()[Q.cell]);
  est.f_pq = fp.mean;
  est.g_pq = fp.gradient;
  est.f_qp = fq.mean;
  est.g_qp = fq.gradient;
  return est;
}

}  // namespace caustic::radiosity
