// Form factors: Lambert's point-to-polygon formula and ray-cast visibility (see
// radiosity/form_factor.h).
#include "radiosity/form_factor.h"

#include <array>
#include <cmath>

namespace caustic::radiosity {

namespace {

struct D3 {
  double x = 0, y = 0, z = 0;
};
D3 d3(Vec3 v) { return {v.x, v.y, v.z}; }
D3 operator+(D3 a, D3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
D3 operator-(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
D3 operator*(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double ddot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 dcross(D3 a, D3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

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
  std::array<D3, 24> v;
  size_t k = 0;
  const D3 dn = d3(n), dx = d3(x);
  const size_t m = std::min<size_t>(polygon.size(), 16);
  for (size_t i = 0; i < m; ++i) {
    const D3 a = d3(polygon[i]) - dx, b = d3(polygon[(i + 1) % m]) - dx;
    const double da = ddot(a, dn), db = ddot(b, dn);
    if (da >= 0) v[k++] = a;
    if ((da >= 0) != (db >= 0)) v[k++] = a + (b - a) * (da / (da - db));
  }
  if (k < 3) return 0;
  double sum = 0;
  for (size_t i = 0; i < k; ++i) {
    const D3 a = v[i], b = v[(i + 1) % k];
    const D3 c = dcross(a, b);
    const double l = std::sqrt(ddot(c, c));
    if (!(l > 0)) continue;
    sum += std::atan2(l, ddot(a, b)) * ddot(c, dn) / l;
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

LinkEstimate estimate_link(const Scene& scene, const Elements& e, uint32_t p, uint32_t q) {
  LinkEstimate est;
  const auto P = e.points(cell_of(p)), Q = e.points(cell_of(q));
  const size_t np = std::min(P.size(), kMaxPoints), nq = std::min(Q.size(), kMaxPoints);
  std::array<double, kMaxPoints> fl{}, gl{};
  bool any = false;
  for (size_t i = 0; i < np; ++i)
    any |= (fl[i] = node_form_factor(e, P[i].p, Elements::facing(P[i].n, side_of(p)), q)) > 0;
  for (size_t j = 0; j < nq; ++j)
    any |= (gl[j] = node_form_factor(e, Q[j].p, Elements::facing(Q[j].n, side_of(q)), p)) > 0;
  if (!any) return est;
  est.facing = true;
  // Shadow rays: receiver point i with source point j, cyclically, both directions at once.
  std::array<uint8_t, kMaxPoints> seen_p{}, sent_p{}, seen_q{}, sent_q{};
  uint32_t arrived = 0;
  const size_t rays = std::max(np, nq);
  auto faces = [&](size_t i, size_t j) {
    const Vec3 d = Q[j].p - P[i].p;
    return dot(d, Elements::facing(P[i].n, side_of(p))) > 0 &&
           dot(d, Elements::facing(Q[j].n, side_of(q))) < 0;
  };
  for (size_t k = 0; k < rays; ++k) {
    // Receiver point i with the first source point from k that faces it (cyclically).
    const size_t i = k % np;
    size_t j = k % nq, tries = 0;
    while (tries < nq && !faces(i, j)) j = (j + 1) % nq, ++tries;
    if (tries == nq || (!(fl[i] > 0) && !(gl[j] > 0))) continue;
    const bool ok = mutually_visible(scene, P[i], Q[j]);
    ++est.rays;
    ++sent_p[i], ++sent_q[j];
    if (ok) ++seen_p[i], ++seen_q[j], ++arrived;
  }
  // Points without a ray of their own take the link's fraction; a link without any ray that
  // could tell (its points all behind one another's horizons) counts as blocked and partial.
  const double all = est.rays ? double(arrived) / est.rays : 0.0;
  est.visibility = float(all);
  est.partial = est.rays == 0 || (arrived > 0 && arrived < est.rays);
  auto fit = [&](std::span<const Point> pts, size_t n, const std::array<double, kMaxPoints>& f,
                 const std::array<uint8_t, kMaxPoints>& seen,
                 const std::array<uint8_t, kMaxPoints>& sent, const Cell& cell, Vec3& grad) {
    std::array<double, kMaxPoints> v{};
    double sum = 0, w = 0;
    for (size_t i = 0; i < n; ++i) {
      v[i] = f[i] * (sent[i] ? double(seen[i]) / sent[i] : all);
      sum += pts[i].weight * v[i];
      w += pts[i].weight;
    }
    const double mean = w > 0 ? sum / w : 0.0;
    grad = plane_gradient(pts, n, v, mean, cell);
    return float(mean);
  };
  auto open = [](std::span<const Point> pts, size_t n, const std::array<double, kMaxPoints>& f) {
    double sum = 0, w = 0;
    for (size_t i = 0; i < n; ++i) sum += pts[i].weight * f[i], w += pts[i].weight;
    return w > 0 ? float(sum / w) : 0.0f;
  };
  est.open_pq = open(P, np, fl);
  est.open_qp = open(Q, nq, gl);
  est.f_pq = fit(P, np, fl, seen_p, sent_p, e.cells()[cell_of(p)], est.g_pq);
  est.f_qp = fit(Q, nq, gl, seen_q, sent_q, e.cells()[cell_of(q)], est.g_qp);
  return est;
}

}  // namespace caustic::radiosity
