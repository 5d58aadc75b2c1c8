// Radiosity elements: cell trees over the lightmap charts (see radiosity/elements.h).
#include "radiosity/elements.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace caustic::radiosity {

namespace {

struct P2 {
  double x = 0, y = 0;
};

/// A polygon in texel space, part of one triangle.
struct TexPiece {
  std::array<P2, 10> v;
  int n = 0;
  uint32_t tri = 0;
};

double signed_area(const P2* v, int n) {
  double a = 0;
  for (int i = 0; i < n; ++i) {
    const P2 p = v[i], q = v[(i + 1) % n];
    a += p.x * q.y - q.x * p.y;
  }
  return 0.5 * a;
}

P2 centroid(const P2* v, int n) {
  double a2 = 0, cx = 0, cy = 0;
  for (int i = 0; i < n; ++i) {
    const P2 p = v[i], q = v[(i + 1) % n];
    const double c = p.x * q.y - q.x * p.y;
    a2 += c;
    cx += (p.x + q.x) * c;
    cy += (p.y + q.y) * c;
  }
  if (a2 == 0) return v[0];
  return {cx / (3 * a2), cy / (3 * a2)};
}

/// Sutherland-Hodgman clipping of a convex polygon to [x0, x1] x [y0, y1]; returns the
/// corner count written to `out` (at most n + 4).
int clip_rect(const TexPiece& in, double x0, double y0, double x1, double y1, TexPiece& out) {
  std::array<P2, 10> a = in.v, b;
  int n = in.n;
  const double bound[4] = {x0, x1, y0, y1};
  for (int side = 0; side < 4 && n > 0; ++side) {
    const bool use_x = side < 2;
    const double s = side % 2 == 0 ? 1.0 : -1.0, at = bound[side];
    auto dist = [&](P2 p) { return s * ((use_x ? p.x : p.y) - at); };
    int m = 0;
    for (int i = 0; i < n && m < 9; ++i) {
      const P2 p = a[size_t(i)], q = a[size_t((i + 1) % n)];
      const double dp = dist(p), dq = dist(q);
      if (dp >= 0) b[size_t(m++)] = p;
      if ((dp >= 0) != (dq >= 0) && m < 10) {
        const double t = dp / (dp - dq);
        b[size_t(m++)] = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
      }
    }
    a = b;
    n = m;
  }
  out.v = a;
  out.n = n;
  out.tri = in.tri;
  return n;
}

/// Whether texel point p lies in the convex polygon (either winding; edges included).
bool contains(const TexPiece& t, P2 p) {
  int sign = 0;
  for (int i = 0; i < t.n; ++i) {
    const P2 a = t.v[size_t(i)], b = t.v[size_t((i + 1) % t.n)];
    const double c = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    if (std::fabs(c) < 1e-12) continue;
    const int s = c > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return false;
    sign = s;
  }
  return true;
}

/// The affine map of one triangle from texel space to world space.
struct TriMap {
  P2 t0;
  double m[2][2] = {{0, 0}, {0, 0}};  // texel offset -> barycentrics (b1, b2)
  Vec3d w0, e1, e2;
  double ratio = 0;  // world m^2 per texel^2
  bool ok = false;
  Vec3d world(P2 p) const {
    const double dx = p.x - t0.x, dy = p.y - t0.y;
    const double b1 = m[0][0] * dx + m[0][1] * dy, b2 = m[1][0] * dx + m[1][1] * dy;
    return w0 + e1 * b1 + e2 * b2;
  }
  P2 barycentric(P2 p) const {
    const double dx = p.x - t0.x, dy = p.y - t0.y;
    return {m[0][0] * dx + m[0][1] * dy, m[1][0] * dx + m[1][1] * dy};
  }
};

TriMap make_map(const SceneData& s, const LightmapAtlas& atlas, uint32_t tri) {
  TriMap map;
  const auto& t = atlas.tri_texel[tri];
  const Triangle& tr = s.triangles[tri];
  map.t0 = {t[0].x, t[0].y};
  const double ax = double(t[1].x) - t[0].x, ay = double(t[1].y) - t[0].y;
  const double bx = double(t[2].x) - t[0].x, by = double(t[2].y) - t[0].y;
  const double det = ax * by - bx * ay;
  map.w0 = to_double(s.positions[tr.v[0]]);
  map.e1 = to_double(s.positions[tr.v[1]]) - map.w0;
  map.e2 = to_double(s.positions[tr.v[2]]) - map.w0;
  const double world = 0.5 * length(cross(map.e1, map.e2));
  if (!(std::fabs(det) > 1e-18) || !(world > 0) || !std::isfinite(world)) return map;
  map.m[0][0] = by / det;
  map.m[0][1] = -bx / det;
  map.m[1][0] = -ay / det;
  map.m[1][1] = ax / det;
  map.ratio = world / (0.5 * std::fabs(det));
  map.ok = true;
  return map;
}

struct Rect {
  int x0, y0, x1, y1;
};

/// The representative point of a set of world pieces: their area centroid when it lies on
/// one of them, else the centroid of the piece nearest to it.
struct Rep {
  Vec3d p;
  Vec3 n;
};

bool inside(const Piece& pc, Vec3d p) {
  const Vec3d n = to_double(pc.normal);
  const Vec3d a0 = to_double(pc.v[0]);
  if (std::fabs(dot(p - a0, n)) > 1e-6 * (1 + length(a0))) return false;
  for (uint32_t i = 0; i < pc.count; ++i) {
    const Vec3d a = to_double(pc.v[i]), b = to_double(pc.v[(i + 1) % pc.count]);
    if (dot(cross(b - a, p - a), n) < -1e-9 * (1 + dot(b - a, b - a))) return false;
  }
  return true;
}

Vec3d piece_centroid(const Piece& pc) {
  Vec3d sum;
  double area = 0;
  const Vec3d a = to_double(pc.v[0]);
  for (uint32_t i = 1; i + 1 < pc.count; ++i) {
    const Vec3d b = to_double(pc.v[i]), c = to_double(pc.v[i + 1]);
    const double t = 0.5 * length(cross(b - a, c - a));
    sum = sum + (a + b + c) * (t / 3);
    area += t;
  }
  return area > 0 ? sum * (1 / area) : a;
}

Rep representative(std::span<const Piece> pieces) {
  Vec3d sum;
  double area = 0;
  for (const Piece& pc : pieces) {
    sum = sum + piece_centroid(pc) * pc.area;
    area += pc.area;
  }
  const Vec3d c = area > 0 ? sum * (1 / area) : piece_centroid(pieces[0]);
  double best = 1e300;
  Rep rep{c, pieces[0].normal};
  for (const Piece& pc : pieces) {
    if (inside(pc, c)) return {c, pc.normal};
    const Vec3d pcc = piece_centroid(pc);
    const double d = dot(pcc - c, pcc - c);
    if (d < best) {
      best = d;
      rep = {pcc, pc.normal};
    }
  }
  return rep;
}

float point_error(Vec3d p) {
  const double m = std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});
  return float(m * 0x1p-20 + 1e-12);
}

}  // namespace

bool has_diffuse_surface(const SceneData& scene) {
  for (const Triangle& t : scene.triangles)
    if (t.material < scene.materials.size() && !scene.materials[t.material].is_specular())
      return true;
  return false;
}

struct Elements::Builder {
  const Scene& scene;
  const SceneData& data;
  const LightmapAtlas& atlas;
  int per_side;
  Elements& out;
  std::vector<TriMap> maps;
  std::vector<Rep> reps;  // by cell
  uint32_t mesh = 0, chart = 0;

  Builder(const Scene& sc, const Lightmaps& lm, int ps, Elements& o)
      : scene(sc), data(sc.data()), atlas(lm.atlas()), per_side(ps), out(o) {
    maps.resize(data.triangles.size());
    for (uint32_t t = 0; t < data.triangles.size(); ++t)
      if (atlas.tri_chart[t] != kNoChart) maps[t] = make_map(data, atlas, t);
  }

  /// The chart's triangles clipped to rectangle r (texel space), parts of positive area.
  std::vector<TexPiece> clip(const Rect& r, std::span<const uint32_t> tris) const {
    std::vector<TexPiece> pieces;
    for (uint32_t t : tris) {
      TexPiece in, o;
      in.tri = t;
      in.n = 3;
      for (int k = 0; k < 3; ++k)
        in.v[size_t(k)] = {atlas.tri_texel[t][size_t(k)].x, atlas.tri_texel[t][size_t(k)].y};
      if (clip_rect(in, r.x0, r.y0, r.x1, r.y1, o) >= 3 &&
          std::fabs(signed_area(o.v.data(), o.n)) * maps[t].ratio > 1e-14)
        pieces.push_back(o);
    }
    return pieces;
  }

  Piece world_piece(const TexPiece& tp) const {
    const TriMap& m = maps[tp.tri];
    Piece pc;
    pc.triangle = tp.tri;
    pc.count = uint32_t(std::min(tp.n, 7));
    for (uint32_t i = 0; i < pc.count; ++i) pc.v[i] = to_float(m.world(tp.v[i]));
    pc.normal = scene.triangles()[tp.tri].ng;
    pc.area = std::fabs(signed_area(tp.v.data(), tp.n)) * m.ratio;
    return pc;
  }

  /// Reflectance and emitted exitance of the surface at texel point p of a triangle.
  std::pair<Color, Color> material_at(uint32_t tri, P2 p) const {
    const Triangle& t = data.triangles[tri];
    SurfaceHit hit;
    hit.prim = tri;
    hit.material = t.material;
    if (t.has_uvs) {
      const P2 b = maps[tri].barycentric(p);
      const Vec2 a = data.uvs[t.v[0]], u1 = data.uvs[t.v[1]], u2 = data.uvs[t.v[2]];
      const float b0 = float(1 - b.x - b.y), b1 = float(b.x), b2 = float(b.y);
      hit.uv = {a.x * b0 + u1.x * b1 + u2.x * b2, a.y * b0 + u1.y * b1 + u2.y * b2};
    }
    const Bsdf bsdf = scene.bsdf(hit);
    return {bsdf.albedo_hint(Vec3(0, 0, 1)), data.materials[t.material].emission * kPi};
  }

  /// Leaf quadrature: one point per cell of a per_side^2 grid over the texel, weighted by the
  /// area of the surface in it, at that surface's centroid (or, when the centroid falls outside
  /// it, at the centroid of its largest triangle part).
  void leaf_points(Cell& c, const std::vector<TexPiece>& tex) {
    c.points_begin = uint32_t(out.points_.size());
    const double step = 1.0 / per_side;
    std::vector<std::pair<TexPiece, double>> parts;
    for (int j = 0; j < per_side; ++j)
      for (int i = 0; i < per_side; ++i) {
        parts.clear();
        double total = 0, cx = 0, cy = 0;
        for (const TexPiece& tp : tex) {
          TexPiece part;
          const double x0 = c.x0 + i * step, y0 = c.y0 + j * step;
          if (clip_rect(tp, x0, y0, x0 + step, y0 + step, part) < 3) continue;
          const double a = std::fabs(signed_area(part.v.data(), part.n)) * maps[tp.tri].ratio;
          if (!(a > 1e-14)) continue;
          const P2 pc = centroid(part.v.data(), part.n);
          total += a, cx += a * pc.x, cy += a * pc.y;
          parts.emplace_back(part, a);
        }
        if (parts.empty()) continue;
        const P2 mid{cx / total, cy / total};
        const auto largest = std::max_element(parts.begin(), parts.end(),
                                              [](auto& a, auto& b) { return a.second < b.second; });
        const TexPiece* home = &largest->first;
        P2 at = centroid(home->v.data(), home->n);
        for (const auto& [part, a] : parts)
          if (contains(part, mid)) home = &part, at = mid;
        const Vec3d w = maps[home->tri].world(at);
        out.points_.push_back(
            {to_float(w), scene.triangles()[home->tri].ng, float(total), point_error(w)});
      }
    if (out.points_.size() == c.points_begin) {  // slivers only: the representative point
      const Rep& r = reps.back();
      out.points_.push_back({to_float(r.p), r.n, float(c.area), point_error(r.p)});
    }
    c.points_end = uint32_t(out.points_.size());
  }

  /// Finishes cell c, whose pieces were just appended to out.pieces_ (their area-weighted
  /// normal sum `nsum`, reflectance and emission summed times area): the averages per area,
  /// the normal, whether it is planar; files it with its representative point. Its id.
  int32_t file_cell(Cell& c, Vec3d nsum) {
    c.pieces_end = uint32_t(out.pieces_.size());
    const auto pieces = std::span(out.pieces_).subspan(c.pieces_begin);
    c.reflectance = c.reflectance / float(c.area);
    c.emission = c.emission / float(c.area);
    const double nl = length(nsum);
    c.normal = nl > 1e-12 * c.area ? to_float(nsum * (1 / nl)) : Vec3();
    c.plane_point = pieces[0].v[0];
    for (const Piece& pc : pieces)
      if (dot(pc.normal, c.normal) < 1 - 1e-5f ||
          std::fabs(dot(pc.v[0] - c.plane_point, c.normal)) > 1e-5f * (1 + length(c.plane_point)))
        c.planar = false;
    const int32_t id = int32_t(out.cells_.size());
    reps.push_back(representative(pieces));
    out.cells_.push_back(c);
    return id;
  }

  /// Creates the cell of rectangle r from its texel pieces and children.
  int32_t make_cell(const Rect& r, const std::vector<TexPiece>& tex, int32_t c0, int32_t c1) {
    Cell c;
    c.mesh = mesh;
    c.chart = chart;
    c.x0 = r.x0, c.y0 = r.y0, c.x1 = r.x1, c.y1 = r.y1;
    c.child = {c0, c1};
    c.pieces_begin = uint32_t(out.pieces_.size());
    Vec3d nsum;
    for (const TexPiece& tp : tex) {
      const Piece pc = world_piece(tp);
      out.pieces_.push_back(pc);
      c.area += pc.area;
      nsum = nsum + to_double(pc.normal) * pc.area;
      for (uint32_t k = 0; k < pc.count; ++k) c.bounds.expand(pc.v[k]);
      const auto [rho, emit] = material_at(tp.tri, centroid(tp.v.data(), tp.n));
      c.reflectance += rho * float(pc.area);
      c.emission += emit * float(pc.area);
    }
    const int32_t id = file_cell(c, nsum);
    for (int32_t ch : {c0, c1})
      if (ch >= 0) out.cells_[size_t(ch)].parent = id;
    if (c0 < 0) {
      ++out.leaves_;
      leaf_points(out.cells_.back(), tex);
    }
    return id;
  }

  /// The cell tree of rectangle r over triangles `tris` of the current chart; -1 when empty.
  int32_t build(const Rect& r, std::span<const uint32_t> tris) {
    const std::vector<TexPiece> tex = clip(r, tris);
    if (tex.empty()) return -1;
    if (r.x1 - r.x0 == 1 && r.y1 - r.y0 == 1) return make_cell(r, tex, -1, -1);
    std::vector<uint32_t> inside;
    for (const TexPiece& tp : tex) inside.push_back(tp.tri);
    Rect a = r, b = r;
    if (r.x1 - r.x0 >= r.y1 - r.y0)
      a.x1 = b.x0 = (r.x0 + r.x1) / 2;
    else
      a.y1 = b.y0 = (r.y0 + r.y1) / 2;
    const int32_t ca = build(a, inside), cb = build(b, inside);
    if (ca < 0 || cb < 0) return ca < 0 ? cb : ca;  // one child only: it stands for this cell
    return make_cell(r, tex, ca, cb);
  }

  /// Points of internal cells: the representative points of their descendants four levels
  /// down (or of the leaves, where a branch ends sooner), weighted by area.
  void internal_points() {
    std::vector<int32_t> frontier, next;
    for (uint32_t ci = 0; ci < out.cells_.size(); ++ci) {
      Cell& c = out.cells_[ci];
      if (c.leaf()) continue;
      frontier.assign(1, int32_t(ci));
      for (int level = 0; level < 4; ++level) {
        next.clear();
        for (int32_t f : frontier) {
          const Cell& fc = out.cells_[size_t(f)];
          if (fc.leaf()) {
            next.push_back(f);
          } else {
            next.push_back(fc.child[0]);
            next.push_back(fc.child[1]);
          }
        }
        frontier.swap(next);
      }
      c.points_begin = uint32_t(out.points_.size());
      for (int32_t f : frontier) {
        const Rep& r = reps[size_t(f)];
        out.points_.push_back(
            {to_float(r.p), r.n, float(out.cells_[size_t(f)].area), point_error(r.p)});
      }
      c.points_end = uint32_t(out.points_.size());
    }
  }

  /// A cluster of two cells of one mesh (Smits et al.'s clustering, here over whole charts):
  /// the union of their pieces, points and bounds; not planar unless both lie in one plane.
  int32_t make_cluster(int32_t a, int32_t b) {
    Cell c;
    c.mesh = mesh;
    c.chart = kNoChart;
    c.child = {a, b};
    c.pieces_begin = uint32_t(out.pieces_.size());
    Vec3d nsum;
    for (int32_t ch : {a, b}) {
      const Cell& k = out.cells_[size_t(ch)];
      for (uint32_t i = k.pieces_begin; i < k.pieces_end; ++i)
        out.pieces_.push_back(out.pieces_[i]);
      c.area += k.area;
      nsum = nsum + to_double(k.normal) * k.area;
      c.bounds.expand(k.bounds.lo);
      c.bounds.expand(k.bounds.hi);
      c.reflectance += k.reflectance * float(k.area);
      c.emission += k.emission * float(k.area);
    }
    const int32_t id = file_cell(c, nsum);
    out.cells_[size_t(a)].parent = out.cells_[size_t(b)].parent = id;
    return id;
  }

  /// A balanced binary tree of clusters over consecutive chart roots [lo, hi) of one mesh.
  int32_t cluster(const std::vector<int32_t>& roots, size_t lo, size_t hi) {
    if (hi - lo == 1) return roots[lo];
    const size_t mid = (lo + hi) / 2;
    const int32_t a = cluster(roots, lo, mid), b = cluster(roots, mid, hi);
    return make_cluster(a, b);
  }

  using ChartTriangles = std::map<uint32_t, std::vector<uint32_t>>;  // chart -> its triangles
  using ChartList = std::vector<std::pair<uint64_t, uint32_t>>;      // (Morton code, chart)

  /// The triangles, ascending, of every chart whose triangles have a sound texel map.
  ChartTriangles chart_triangles() const {
    ChartTriangles charts;
    for (uint32_t t = 0; t < data.triangles.size(); ++t)
      if (atlas.tri_chart[t] != kNoChart && maps[t].ok) charts[atlas.tri_chart[t]].push_back(t);
    return charts;
  }

  /// The Morton code of c on a 1024^3 grid over the box from lo with extent ext.
  static uint64_t morton_code(Vec3 c, Vec3 lo, Vec3 ext) {
    uint64_t code = 0;
    uint32_t q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = uint32_t(std::clamp(ext[k] > 0 ? (c[k] - lo[k]) / ext[k] : 0.0f, 0.0f, 1.0f) * 1023);
    for (int bit = 9; bit >= 0; --bit)
      for (int k = 0; k < 3; ++k) code = code << 1 | ((q[k] >> bit) & 1u);
    return code;
  }

  /// Charts by mesh, each mesh's in Morton order of their centroids, so that the clusters over
  /// consecutive charts are compact (a curved mesh has one chart per triangle).
  std::map<uint32_t, ChartList> charts_by_mesh(const ChartTriangles& charts) const {
    Bounds all;
    for (const Vec3& v : data.positions) all.expand(v);
    const Vec3 lo = all.lo, ext = all.extent();
    std::map<uint32_t, ChartList> by_mesh;
    for (const auto& [id, tris] : charts) {
      Vec3 c;
      for (uint32_t t : tris)
        for (uint32_t v : data.triangles[t].v) c += data.positions[v];
      by_mesh[atlas.tri_mesh[tris[0]]].push_back(
          {morton_code(c / float(3 * tris.size()), lo, ext), id});
    }
    for (auto& [m, list] : by_mesh) std::sort(list.begin(), list.end());
    return by_mesh;
  }

  /// The texel rectangle over a chart's triangles, at least one texel wide and high.
  Rect chart_rect(const std::vector<uint32_t>& tris) const {
    double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
    for (uint32_t t : tris)
      for (const Vec2& v : atlas.tri_texel[t]) {
        lo_x = std::min(lo_x, double(v.x)), hi_x = std::max(hi_x, double(v.x));
        lo_y = std::min(lo_y, double(v.y)), hi_y = std::max(hi_y, double(v.y));
      }
    return {int(std::floor(lo_x)), int(std::floor(lo_y)),
            std::max(int(std::ceil(hi_x)), int(std::floor(lo_x)) + 1),
            std::max(int(std::ceil(hi_y)), int(std::floor(lo_y)) + 1)};
  }

  /// The cell trees of mesh m's charts, in their order, and one root clustering them.
  void build_mesh(uint32_t m, const ChartList& list, const ChartTriangles& charts) {
    std::vector<int32_t> mesh_roots;
    for (const auto& [code, id] : list) {
      const std::vector<uint32_t>& tris = charts.at(id);
      mesh = m;
      chart = id;
      const int32_t root = build(chart_rect(tris), tris);
      if (root >= 0) mesh_roots.push_back(root);
    }
    if (mesh_roots.empty()) return;
    mesh = m;
    out.roots_.push_back(uint32_t(cluster(mesh_roots, 0, mesh_roots.size())));
  }

  /// Each cell's centroid: the weighted mean of its quadrature points.
  void set_centroids() {
    for (Cell& c : out.cells_) {
      Vec3d sum;
      double w = 0;
      for (uint32_t i = c.points_begin; i < c.points_end; ++i) {
        sum = sum + to_double(out.points_[i].p) * out.points_[i].weight;
        w += out.points_[i].weight;
      }
      c.centroid = w > 0 ? to_float(sum * (1 / w)) : out.points_[c.points_begin].p;
    }
  }

  void run() {
    const ChartTriangles charts = chart_triangles();
    for (const auto& [m, list] : charts_by_mesh(charts)) build_mesh(m, list, charts);
    internal_points();
    set_centroids();
    for (uint32_t r : out.roots_) out.total_area_ += out.cells_[r].area;
  }
};

Elements::Elements(const Scene& scene, const Lightmaps& maps, int points_per_side) {
  if (points_per_side < 1 || points_per_side > 4)
    throw std::invalid_argument("radiosity: quadrature points per texel side must be in 1..4");
  Builder(scene, maps, points_per_side, *this).run();
  if (cells_.empty())
    throw std::invalid_argument(
        "the scene has no diffuse surface: every surface is an ideal mirror or glass, so "
        "radiosity has no patches");
}

}  // namespace caustic::radiosity
