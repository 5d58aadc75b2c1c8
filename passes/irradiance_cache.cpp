// Ward's irradiance cache with Ward-Heckbert gradients, pixel-footprint radius clamping and
// Krivanek's neighbour clamping, in an octree. Formulas and rules: docs/irradiance-cache.md.
#include "passes/irradiance_cache.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace caustic {

namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr int kMaxDepth = 20;
// Octree pruning compares a box distance with a radius; these slacks (relative to the reach,
// and to the cell's coordinates) keep float rounding of the box from ever pruning a record
// that the exact per-record test would accept.
constexpr float kPruneSlack = 1.0f + 1e-4f;
constexpr float kBoxSlack = 1e-6f;
constexpr float kMinError = 1e-6f;  // weight cap 1/kMinError where a record matches exactly

bool finite(float v) { return std::isfinite(v); }

// Ward's error term eps_i = |p - p_i| / r_i + sqrt(1 - n.n_i) when record i is usable at
// (p, n) (eps_i < a, normals not opposed, p_i not in front of p); otherwise a negative value.
float usable_error(const CacheRecord& rec, Vec3 p, Vec3 n, float a) {
  float ndot = dot(n, rec.n);
  if (!(ndot > 0)) return -1;  // facing away (explicit, since a may exceed 1)
  float normal_term = safe_sqrt(1 - ndot);
  if (normal_term >= a) return -1;
  Vec3 d = p - rec.p;
  float dist = length(d);
  float err = dist / rec.r + normal_term;  // r > 0 (sanitised on insert); r = inf -> 0
  if (!(err < a)) return -1;
  // Ward's "in front" test: d_i = (p - p_i).(n + n_i)/2 < -tolerance means p_i lies above the
  // tangent plane at p. Tolerance: 1% of the distance plus float noise of the coordinates.
  float scale = std::max(max_component(vabs(p)), max_component(vabs(rec.p)));
  float tol = 0.01f * dist + 1e-6f * scale;
  if (dot(d, n + rec.n) * 0.5f < -tol) return -1;
  return err;
}

// E_i'(p, n) = E_i + (n_i x n).grad_r + (p - p_i).grad_t, clamped at 0 per channel.
Color extrapolate(const CacheRecord& rec, Vec3 p, Vec3 n, bool gradients) {
  if (!gradients) return rec.e;
  Vec3 c = cross(rec.n, n), d = p - rec.p;
  Color e = rec.e;
  for (int i = 0; i < 3; ++i) e += rec.grad_r[i] * c[i] + rec.grad_t[i] * d[i];
  return vmax(e, Color(0.0f));
}

struct Accumulator {
  Color sum{0.0f};
  float weight = 0;
  void add(const CacheRecord& rec, float err, Vec3 p, Vec3 n, bool gradients) {
    float w = 1.0f / std::max(err, kMinError);
    sum += w * extrapolate(rec, p, n, gradients);
    weight += w;
  }
  std::optional<Color> result() const {
    if (!(weight > 0)) return std::nullopt;
    return sum / weight;
  }
};

// Query normal: unit length, or nothing for a zero / non-finite normal.
std::optional<Vec3> unit_normal(Vec3 n) {
  float l2 = length_squared(n);
  if (!(l2 > 0) || !std::isfinite(l2)) return std::nullopt;
  return n / std::sqrt(l2);
}

float box_distance_squared(Vec3 p, Vec3 lo, float size) {
  float eps = kBoxSlack * (max_component(vabs(lo)) + size);
  float d2 = 0;
  for (int i = 0; i < 3; ++i) {
    float v = p[i];
    float a = lo[i] - eps, b = lo[i] + size + eps;
    if (v < a)
      d2 += sqr(a - v);
    else if (v > b)
      d2 += sqr(v - b);
  }
  return d2;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Options

void CacheOptions::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("irradiance cache: " + what);
  };
  if (!finite(accuracy) || !(accuracy > 0) || accuracy > 10)
    fail("accuracy must be in (0, 10], got " + std::to_string(accuracy));
  if (!finite(min_pixels) || !finite(max_pixels)) fail("min_pixels and max_pixels must be finite");
  if (!(min_pixels > 0)) fail("min_pixels must be > 0, got " + std::to_string(min_pixels));
  if (!(min_pixels <= max_pixels))
    fail("min_pixels (" + std::to_string(min_pixels) + ") must not exceed max_pixels (" +
         std::to_string(max_pixels) + ")");
  if (finest_stride < 1 || coarsest_stride < finest_stride || coarsest_stride > 4096)
    fail("overture strides must satisfy 1 <= finest <= coarsest <= 4096");
}

// ---------------------------------------------------------------------------------------
// Hemisphere gather geometry

std::vector<Vec3> stratified_gather_directions(int m, int n, std::span<const Vec2> jitter) {
  if (m < 1 || n < 1)
    throw std::invalid_argument("stratified_gather_directions: m and n must be >= 1");
  if (jitter.size() != static_cast<size_t>(m) * static_cast<size_t>(n))
    throw std::invalid_argument("stratified_gather_directions: need m * n jitter values");
  std::vector<Vec3> dirs(jitter.size());
  for (int j = 0; j < m; ++j) {
    for (int k = 0; k < n; ++k) {
      Vec2 u = jitter[static_cast<size_t>(j) * n + k];
      float ux = clamp(u.x, 0.0f, 0x1.fffffep-1f), uy = clamp(u.y, 0.0f, 0x1.fffffep-1f);
      // sin^2(theta) = (j + u) / M; cos computed from (M - j - u) / M to keep grazing precision.
      double s2 = (j + static_cast<double>(ux)) / m;
      double c2 = (m - j - static_cast<double>(ux)) / m;
      double sin_t = std::sqrt(std::max(s2, 0.0)), cos_t = std::sqrt(std::max(c2, 0.0));
      double phi = 2 * kPiD * (k + static_cast<double>(uy)) / n;
      dirs[static_cast<size_t>(j) * n + k] =
          Vec3(static_cast<float>(sin_t * std::cos(phi)), static_cast<float>(sin_t * std::sin(phi)),
               static_cast<float>(cos_t));
    }
  }
  return dirs;
}

namespace {

void check_gather(const HemisphereGather& gather) {
  if (gather.m < 1 || gather.n < 1)
    throw std::invalid_argument("make_record: gather m and n must be >= 1");
  const size_t count = static_cast<size_t>(gather.m) * static_cast<size_t>(gather.n);
  if (gather.radiance.size() != count || gather.distance.size() != count ||
      (!gather.local_dirs.empty() && gather.local_dirs.size() != count))
    throw std::invalid_argument("make_record: gather arrays must hold m * n entries");
}

/// A gather's samples as the formulas read them, stratum (j, k) at index j * N + k. Sanitised:
/// radiance non-finite or negative -> 0; a NaN or +inf distance -> miss (inf); a distance <= 0
/// (-inf included) -> 0 (a hit at the origin).
struct GatherSamples {
  int M, N;
  std::vector<Color> L;
  std::vector<double> dist;
  size_t count() const { return L.size(); }
  size_t at(int j, int k) const { return static_cast<size_t>(j) * N + k; }
};

GatherSamples sanitised_samples(const HemisphereGather& gather) {
  const size_t count = static_cast<size_t>(gather.m) * static_cast<size_t>(gather.n);
  GatherSamples s{gather.m, gather.n, std::vector<Color>(count), std::vector<double>(count)};
  for (size_t i = 0; i < count; ++i) {
    Color c = gather.radiance[i];
    for (int ch = 0; ch < 3; ++ch) {
      float v = c[ch];
      c[ch] = (std::isfinite(v) && v > 0) ? v : 0.0f;
    }
    s.L[i] = c;
    float d = gather.distance[i];
    s.dist[i] = std::isnan(d) || d == kInf ? kInf : std::max(0.0, double(d));
  }
  return s;
}

/// Record radii clamped to [lo, hi] pixel footprints (no clamp without a usable footprint),
/// and the floor distances are raised to in the translation gradient (zero distances).
struct RadiusClamp {
  double lo, hi, grad_floor;
};

RadiusClamp radius_clamp(float pixel_footprint, const CacheOptions& options) {
  const bool have_footprint = std::isfinite(pixel_footprint) && pixel_footprint > 0;
  const double r_lo = have_footprint ? double(options.min_pixels) * pixel_footprint : 0.0;
  const double r_hi = have_footprint ? double(options.max_pixels) * pixel_footprint : kInf;
  return {r_lo, r_hi, have_footprint ? r_lo : 1e-30};
}

/// pi / (M N): each stratum's projected solid angle.
double stratum_cell(const GatherSamples& s) { return kPiD / static_cast<double>(s.count()); }

/// E = pi / (M N) sum L_jk, per channel, capped at the largest float.
Color gather_irradiance(const GatherSamples& s) {
  double e[3] = {0, 0, 0};
  for (size_t i = 0; i < s.count(); ++i)
    for (int ch = 0; ch < 3; ++ch) e[ch] += s.L[i][ch];
  const double cell = stratum_cell(s);
  constexpr double kMaxF = std::numeric_limits<float>::max();
  return Color(float(std::min(e[0] * cell, kMaxF)), float(std::min(e[1] * cell, kMaxF)),
               float(std::min(e[2] * cell, kMaxF)));
}

/// Harmonic mean distance R = M N / sum 1/r_jk, clamped; misses add 0, zero distances make
/// R = 0, which becomes the smallest normal float. Infinite only without a footprint and
/// with every ray missing.
float harmonic_radius(const GatherSamples& s, const RadiusClamp& clamp) {
  double inv_sum = 0;
  for (double d : s.dist) {
    if (d == kInf) continue;
    inv_sum += d > 0 ? 1.0 / d : kInf;
  }
  double R = inv_sum > 0 ? static_cast<double>(s.count()) / inv_sum : kInf;  // all misses -> inf
  R = std::clamp(R, clamp.lo, clamp.hi);
  if (!(R > 0)) R = std::numeric_limits<float>::min();
  return static_cast<float>(R);
}

/// The strata's theta boundaries: sin(theta_j-) = sqrt(j / M), cos^2(theta_j-) = (M - j) / M.
struct ThetaBoundaries {
  std::vector<double> sin_b, cos2_b;
};

ThetaBoundaries theta_boundaries(int M) {
  ThetaBoundaries b{std::vector<double>(M + 1), std::vector<double>(M + 1)};
  for (int j = 0; j <= M; ++j) {
    b.sin_b[j] = std::sqrt(static_cast<double>(j) / M);
    b.cos2_b[j] = static_cast<double>(M - j) / M;
  }
  return b;
}

/// A gradient's components along the frame's s and t axes, per colour channel.
using LocalGradient = std::array<std::array<double, 3>, 2>;

// Rotation gradient (Ward and Heckbert 1992): grad_r = int L (n x w) dw
// = int L sin(theta) v(phi) dw with v(phi) = (-sin phi, cos phi, 0), the tangent direction
// at phi + pi/2. Ward and Heckbert's sum pi / (M N) sum_k v_k sum_j tan(theta_j) L_jk takes
// tan at one theta per stratum; here each stratum gets the exact mean of tan(theta) over it
// (exact when L is constant over the stratum, as the translation gradient assumes):
//   pi / (M N) T_j = int_cell sin^2(theta) dtheta / N = (1 / 2N) [theta - sin cos]_{j-}^{j+},
// so grad_r = sum_k v(phi_k) sum_j (pi / (M N)) T_j L_jk, phi_k the stratum centre. The
// centre's tan is biased low for fields that reach the horizon (-11 % at M = 16, -6 % at
// M = 64) and the sample's own tan has an infinite-variance tail: docs/irradiance-cache.md.
// Ward and Heckbert write -tan with their orientation of v; with v at phi + pi/2 and
// E(n') ~ E + (n x n').grad_r the sign is +.
LocalGradient rotation_gradient(const GatherSamples& s, const ThetaBoundaries& b) {
  const int M = s.M, N = s.N;
  const double cell = stratum_cell(s);
  LocalGradient gr{};
  auto tan_primitive = [&](int i) {  // theta - sin(theta) cos(theta) at boundary i
    return std::asin(std::min(b.sin_b[i], 1.0)) - b.sin_b[i] * std::sqrt(b.cos2_b[i]);
  };
  for (int j = 0; j < M; ++j) {
    double f = cell * M * (tan_primitive(j + 1) - tan_primitive(j));  // pi / (M N) T_j
    for (int k = 0; k < N; ++k) {
      double phi_c = 2 * kPiD * (k + 0.5) / N;
      double vx = -std::sin(phi_c) * f, vy = std::cos(phi_c) * f;
      const Color& l = s.L[s.at(j, k)];
      for (int ch = 0; ch < 3; ++ch) {
        gr[0][ch] += vx * l[ch];
        gr[1][ch] += vy * l[ch];
      }
    }
  }
  return gr;
}

/// 1 / min(r_a, r_b), the floor raising zero distances; 0 when both miss.
double inv_min_dist(const GatherSamples& s, size_t a, size_t b, double grad_floor) {
  double r = std::min(s.dist[a], s.dist[b]);
  if (r == kInf) return 0.0;
  return 1.0 / std::max(r, grad_floor);
}

/// Adds w (L_a - L_b) along the local direction (x, y) to g, per channel.
void add_difference(LocalGradient& g, const GatherSamples& s, size_t a, size_t b, double x,
                    double y, double w) {
  for (int ch = 0; ch < 3; ++ch) {
    double dl = double(s.L[a][ch]) - s.L[b][ch];
    g[0][ch] += x * w * dl;
    g[1][ch] += y * w * dl;
  }
}

// Translation gradient (Ward and Heckbert 1992), from the motion of the cell boundaries:
//   grad_t = sum_k [ U_k sum_{j=1}^{M-1} sin(theta_j-) cos^2(theta_j-) / min(r_jk, r_j-1,k)
//                                       * (L_jk - L_j-1,k)
//                  + v(phi_k-) sum_{j=0}^{M-1} (sin theta_j+ - sin theta_j-) / min(r_jk, r_j,k-1)
//                                       * (L_jk - L_j,k-1) ]
// with U_k = int u dphi over the phi cell (Ward-Heckbert: (2 pi / N) u(phi_k)), k - 1 taken
// mod N. The j = 0 boundary is the pole (sin = 0) and the j = M one the horizon (cos = 0):
// neither contributes. Pairs that both miss contribute 0 (1 / inf).
LocalGradient translation_gradient(const GatherSamples& s, const ThetaBoundaries& b,
                                   double grad_floor) {
  const int M = s.M, N = s.N;
  // Exact integral of u(phi) = (cos phi, sin phi) over a phi cell: 2 sin(pi/N) u(phi_centre).
  const double chord = 2 * std::sin(kPiD / N);
  LocalGradient gt{};
  for (int k = 0; k < N; ++k) {
    double phi_c = 2 * kPiD * (k + 0.5) / N, phi_b = 2 * kPiD * k / N;
    double ux = std::cos(phi_c) * chord, uy = std::sin(phi_c) * chord;
    double vx = -std::sin(phi_b), vy = std::cos(phi_b);
    int km1 = (k + N - 1) % N;
    for (int j = 1; j < M; ++j) {
      double w = b.sin_b[j] * b.cos2_b[j] * inv_min_dist(s, s.at(j, k), s.at(j - 1, k), grad_floor);
      if (w != 0) add_difference(gt, s, s.at(j, k), s.at(j - 1, k), ux, uy, w);
    }
    if (km1 == k) continue;  // N = 1: no phi boundary
    for (int j = 0; j < M; ++j) {
      double w =
          (b.sin_b[j + 1] - b.sin_b[j]) * inv_min_dist(s, s.at(j, k), s.at(j, km1), grad_floor);
      if (w != 0) add_difference(gt, s, s.at(j, k), s.at(j, km1), vx, vy, w);
    }
  }
  return gt;
}

/// Local (s, t) components to world space; a non-finite gradient (overflow from a zero
/// distance without a footprint) is dropped.
std::array<Color, 3> world_gradient(const LocalGradient& g, const Frame& frame) {
  std::array<Color, 3> out;
  bool ok = true;
  for (int axis = 0; axis < 3; ++axis) {
    for (int ch = 0; ch < 3; ++ch) {
      double v = g[0][ch] * frame.s[axis] + g[1][ch] * frame.t[axis];
      float f = static_cast<float>(v);
      ok = ok && std::isfinite(f);
      out[axis][ch] = f;
    }
  }
  if (!ok)
    for (int axis = 0; axis < 3; ++axis) out[axis] = Color(0.0f);
  return out;
}

}  // namespace

// The strata geometry (not gather.local_dirs) enters the formulas: the gather is assumed to
// come from stratified_gather_directions (one sample per stratum, index j * N + k).
CacheRecord make_record(Vec3 p, const Frame& frame, const HemisphereGather& gather,
                        float pixel_footprint, const CacheOptions& options) {
  options.validate();
  check_gather(gather);
  const GatherSamples samples = sanitised_samples(gather);
  const RadiusClamp clamp = radius_clamp(pixel_footprint, options);
  const ThetaBoundaries theta = theta_boundaries(samples.M);
  CacheRecord rec;
  rec.p = p;
  rec.n = frame.n;
  rec.e = gather_irradiance(samples);
  rec.r = harmonic_radius(samples, clamp);
  const std::array<Color, 3> grad_r = world_gradient(rotation_gradient(samples, theta), frame);
  const std::array<Color, 3> grad_t =
      world_gradient(translation_gradient(samples, theta, clamp.grad_floor), frame);
  std::copy(grad_r.begin(), grad_r.end(), rec.grad_r);
  std::copy(grad_t.begin(), grad_t.end(), rec.grad_t);
  return rec;
}

// ---------------------------------------------------------------------------------------
// The cache and its octree

struct IrradianceCache::Node {
  Vec3 lo;
  float size = 0;
  // Bounds on r over every record in this subtree: max_r is raised on insertion and never
  // lowered (radii only shrink), min_r is lowered whenever a record in the subtree shrinks.
  float max_r = 0, min_r = kInf;
  std::array<int32_t, 8> child{-1, -1, -1, -1, -1, -1, -1, -1};
  std::vector<uint32_t> items;  // record indices, in insertion (or re-filing) order
};

IrradianceCache::IrradianceCache(Bounds bounds, CacheOptions options)
    : options_(options), bounds_(bounds) {
  options_.validate();
  // Root cell: a cube around the bounds, padded by 0.1 %. Empty or non-finite bounds give a
  // unit cube at the origin (every record is still found: those outside live at the root).
  Vec3 lo(-0.5f), size3(1.0f);
  if (!bounds.empty() && is_finite(bounds.lo) && is_finite(bounds.hi)) {
    lo = bounds.lo;
    size3 = bounds.extent();
  }
  float size = max_component(size3);
  Vec3 c = lo + size3 * 0.5f;
  if (!(size > 0)) size = std::max(1e-3f * max_component(vabs(c)), 1e-3f);
  size *= 1.002f;
  Node root;
  root.lo = c - Vec3(size * 0.5f);
  root.size = size;
  nodes_.push_back(std::move(root));
}

IrradianceCache::IrradianceCache(const IrradianceCache&) = default;
IrradianceCache::IrradianceCache(IrradianceCache&&) noexcept = default;
IrradianceCache& IrradianceCache::operator=(const IrradianceCache&) = default;
IrradianceCache& IrradianceCache::operator=(IrradianceCache&&) noexcept = default;
IrradianceCache::~IrradianceCache() = default;

namespace {

// The node a record belongs to: the deepest cell containing p whose size is at least the
// diameter 2 a r of the record's region of influence (Ward's rule: the influence sphere
// then lies within the cell grown by half its size on every side). Records outside the root
// cell, or larger than it, stay at the root. Creates nodes on the way; widens [min_r, max_r]
// on the path to include r. Template so that it can reach the private Node type through the caller.
template <class NodeVec>
uint32_t file_node(NodeVec& nodes, Vec3 p, float r, float a) {
  uint32_t idx = 0;
  nodes[0].max_r = std::max(nodes[0].max_r, r);
  nodes[0].min_r = std::min(nodes[0].min_r, r);
  const auto& root = nodes[0];
  bool inside = true;
  for (int i = 0; i < 3; ++i)
    inside = inside && p[i] >= root.lo[i] && p[i] <= root.lo[i] + root.size;
  if (!inside) return 0;
  float diameter = 2 * a * r;
  for (int depth = 0; depth < kMaxDepth; ++depth) {
    float half = nodes[idx].size * 0.5f;
    if (!(half >= diameter)) break;
    Vec3 lo = nodes[idx].lo;
    int octant = 0;
    Vec3 clo = lo;
    for (int i = 0; i < 3; ++i) {
      if (p[i] >= lo[i] + half) {
        octant |= 1 << i;
        clo[i] = lo[i] + half;
      }
    }
    int32_t c = nodes[idx].child[octant];
    if (c < 0) {
      c = static_cast<int32_t>(nodes.size());
      typename NodeVec::value_type node;
      node.lo = clo;
      node.size = half;
      nodes[idx].child[octant] = c;  // before push_back: the reference would dangle
      nodes.push_back(std::move(node));
    }
    idx = static_cast<uint32_t>(c);
    nodes[idx].max_r = std::max(nodes[idx].max_r, r);
    nodes[idx].min_r = std::min(nodes[idx].min_r, r);
  }
  return idx;
}

// Visits the records of the root always, and of a child subtree when its cell is within
// reach(child) of p (a negative reach skips it). visit(i) returns false to stop.
template <class NodeVec, class Reach, class Visit>
void walk(const NodeVec& nodes, Vec3 p, Reach reach, Visit visit) {
  std::array<uint32_t, 8 * (kMaxDepth + 2)> stack;
  size_t top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const auto& node = nodes[stack[--top]];
    for (uint32_t i : node.items)
      if (!visit(i)) return;
    for (int32_t c : node.child) {
      if (c < 0) continue;
      const auto& ch = nodes[static_cast<size_t>(c)];
      float r = reach(ch);
      if (!(r >= 0)) continue;
      r *= kPruneSlack;
      if (box_distance_squared(p, ch.lo, ch.size) <= r * r) stack[top++] = static_cast<uint32_t>(c);
    }
  }
}

}  // namespace

std::optional<Color> IrradianceCache::interpolate(Vec3 p, Vec3 n) const {
  auto un = unit_normal(n);
  if (!un || records_.empty()) return std::nullopt;
  const float a = options_.accuracy;
  Accumulator acc;
  walk(
      nodes_, p, [a](const Node& nd) { return a * nd.max_r; },
      [&](uint32_t i) {
        float err = usable_error(records_[i], p, *un, a);
        if (err >= 0) acc.add(records_[i], err, p, *un, options_.gradients);
        return true;
      });
  return acc.result();
}

bool IrradianceCache::covered(Vec3 p, Vec3 n) const {
  auto un = unit_normal(n);
  if (!un || records_.empty()) return false;
  const float a = options_.accuracy;
  bool found = false;
  walk(
      nodes_, p, [a](const Node& nd) { return a * nd.max_r; },
      [&](uint32_t i) {
        found = usable_error(records_[i], p, *un, a) >= 0;
        return !found;
      });
  return found;
}

std::optional<Color> IrradianceCache::interpolate_scan(Vec3 p, Vec3 n) const {
  auto un = unit_normal(n);
  if (!un) return std::nullopt;
  Accumulator acc;
  for (const CacheRecord& rec : records_) {
    float err = usable_error(rec, p, *un, options_.accuracy);
    if (err >= 0) acc.add(rec, err, p, *un, options_.gradients);
  }
  return acc.result();
}

namespace {

void check_batch(std::span<const CacheRecord> records) {
  for (const CacheRecord& in : records) {
    if (!is_finite(in.p) || !is_finite(in.n))
      throw std::invalid_argument(
          "IrradianceCache::insert: record position and normal must be finite");
    if (!unit_normal(in.n))
      throw std::invalid_argument("IrradianceCache::insert: record normal must be non-zero");
  }
}

/// A checked record as the cache keeps it: unit normal, irradiance >= 0 and finite, gradients
/// finite, radius > 0 (inf allowed).
CacheRecord sanitised_record(const CacheRecord& in) {
  CacheRecord rec = in;
  rec.n = *unit_normal(in.n);
  for (int ch = 0; ch < 3; ++ch)
    rec.e[ch] = std::isfinite(rec.e[ch]) && rec.e[ch] > 0 ? rec.e[ch] : 0.0f;
  for (int i = 0; i < 3; ++i) {
    if (!is_finite(rec.grad_t[i])) rec.grad_t[i] = Color(0.0f);
    if (!is_finite(rec.grad_r[i])) rec.grad_r[i] = Color(0.0f);
  }
  if (!(rec.r > 0)) rec.r = std::numeric_limits<float>::min();  // also NaN
  return rec;
}

// Neighbour clamping (Krivanek et al. 2006): radii obey the triangle inequality
// r_i <= r_j + |p_i - p_j|.

/// 1. A new record's radius at p: min(r, r_j + d) over the records with r_j + d < r; a
///    subtree is skipped when its cell is farther than r - (its min_r), r as lowered so far.
///    The result is a minimum, so it does not depend on the visiting order.
template <class NodeVec>
float neighbour_clamped_radius(const NodeVec& nodes, const std::vector<CacheRecord>& records,
                               Vec3 p, float r) {
  walk(
      nodes, p, [&](const auto& nd) { return r - nd.min_r; },
      [&](uint32_t i) {
        float d = length(p - records[i].p);
        r = std::min(r, records[i].r + d);
        return true;
      });
  return r;
}

/// 2. The existing radii a new record (p, r) lowers: (j, r + d) for the records with
///    r + d < r_j (subtrees farther than (their max_r) - r skipped).
template <class NodeVec>
std::vector<std::pair<uint32_t, float>> shrunk_neighbours(const NodeVec& nodes,
                                                          const std::vector<CacheRecord>& records,
                                                          Vec3 p, float r) {
  std::vector<std::pair<uint32_t, float>> shrink;  // (record, new radius)
  walk(
      nodes, p, [&](const auto& nd) { return nd.max_r - r; },
      [&](uint32_t i) {
        float shrunk = r + length(p - records[i].p);
        if (shrunk < records[i].r) shrink.emplace_back(i, shrunk);
        return true;
      });
  return shrink;
}

/// Moves record i from the node holding it to `target`.
template <class NodeVec>
void move_record(NodeVec& nodes, std::vector<uint32_t>& node_of, uint32_t i, uint32_t target) {
  uint32_t old = node_of[i];
  if (target == old) return;
  auto& items = nodes[old].items;
  items.erase(std::find(items.begin(), items.end(), i));
  nodes[target].items.push_back(i);
  node_of[i] = target;
}

}  // namespace

void IrradianceCache::insert(std::span<const CacheRecord> records) {
  const float a = options_.accuracy;
  // Check the whole batch first, so that a bad record leaves the cache unchanged.
  check_batch(records);
  records_.reserve(records_.size() + records.size());
  node_of_.reserve(node_of_.size() + records.size());
  for (const CacheRecord& in : records) {
    CacheRecord rec = sanitised_record(in);
    if (options_.neighbor_clamping && !records_.empty()) {
      rec.r = neighbour_clamped_radius(nodes_, records_, rec.p, rec.r);
      // Each shrunk record is re-filed into the (deeper) node that matches its new radius;
      // that node is a descendant of the old one, since both contain p_j.
      for (auto [i, shrunk] : shrunk_neighbours(nodes_, records_, rec.p, rec.r)) {
        records_[i].r = shrunk;
        move_record(nodes_, node_of_, i,
                    file_node(nodes_, records_[i].p, shrunk, a));  // also lowers min_r
      }
    }
    uint32_t index = static_cast<uint32_t>(records_.size());
    uint32_t node = file_node(nodes_, rec.p, rec.r, a);
    records_.push_back(rec);
    nodes_[node].items.push_back(index);
    node_of_.push_back(node);
  }
}

}  // namespace caustic
