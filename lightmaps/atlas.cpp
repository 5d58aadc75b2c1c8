// Lightmap atlases (see lightmaps/atlas.h and docs/lightmaps.md).
#include "lightmaps/atlas.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <tuple>

namespace caustic {

void AtlasOptions::validate() const {
  if (!(texels_per_meter >= 0) || !std::isfinite(texels_per_meter) || texels_per_meter > 1e6f)
    throw std::invalid_argument(
        "lightmap texels per metre must be in [0, 1e6] (0 = from the texel budget)");
  if (texels_per_meter == 0 && (texel_budget < 16 || texel_budget > kMaxTexelBudget))
    throw std::invalid_argument("lightmap texel budget must be in 16..2^28");
  if (padding < 1 || padding > 16)
    throw std::invalid_argument("lightmap padding must be in 1..16 texels");
  if (max_resolution < 4 || max_resolution > 16384)
    throw std::invalid_argument("lightmap max resolution must be in 4..16384");
}

namespace {

struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void join(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);  // the smaller index is the root
  }
};

struct DVec {
  double x = 0, y = 0, z = 0;
};
DVec dv(Vec3 v) { return {v.x, v.y, v.z}; }
DVec operator-(DVec a, DVec b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double ddot(DVec a, DVec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
DVec dcross(DVec a, DVec b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double dlen(DVec a) { return std::sqrt(ddot(a, a)); }

double world_area(const SceneData& s, const Triangle& t) {
  DVec a = dv(s.positions[t.v[0]]);
  return 0.5 * dlen(dcross(dv(s.positions[t.v[1]]) - a, dv(s.positions[t.v[2]]) - a));
}

double uv_area(Vec2 a, Vec2 b, Vec2 c) {
  return 0.5 * std::fabs((double(b.x) - a.x) * (double(c.y) - a.y) -
                         (double(c.x) - a.x) * (double(b.y) - a.y));
}

/// Why the mesh's TEXCOORD_1 cannot serve as its atlas; empty when it can.
std::string uv1_problem(const SceneData& s, const std::vector<uint32_t>& tris, double& uv_total) {
  uv_total = 0;
  if (s.uv1s.size() != s.positions.size()) return "no TEXCOORD_1";
  for (uint32_t i : tris) {
    const Triangle& t = s.triangles[i];
    if (!t.has_uv1) return "not every primitive has TEXCOORD_1";
    for (uint32_t v : t.v) {
      Vec2 u = s.uv1s[v];
      if (!(u.x >= -1e-4f && u.x <= 1 + 1e-4f && u.y >= -1e-4f && u.y <= 1 + 1e-4f))
        return "TEXCOORD_1 leaves [0, 1]";
    }
    double a = uv_area(s.uv1s[t.v[0]], s.uv1s[t.v[1]], s.uv1s[t.v[2]]);
    if (!(a > 1e-14)) return "a triangle has zero TEXCOORD_1 area";
    uv_total += a;
  }
  return "";
}

/// A chart of automatic layout: its triangles, plane frame and size in texels.
struct Chart {
  std::vector<uint32_t> tris;
  Frame frame;
  DVec origin;
  double min_x = 0, min_y = 0;
  int w = 0, h = 0;  // rectangle in texels, padding included
  int x0 = 0, y0 = 0;
};

/// Connected coplanar regions: triangles sharing an edge (equal endpoint positions) whose
/// geometric normals agree within about 0.8 degrees.
std::vector<Chart> planar_charts(const SceneData& s, const std::vector<uint32_t>& tris) {
  const size_t n = tris.size();
  std::vector<DVec> normal(n);
  for (size_t i = 0; i < n; ++i) {
    const Triangle& t = s.triangles[tris[i]];
    DVec a = dv(s.positions[t.v[0]]);
    DVec c = dcross(dv(s.positions[t.v[1]]) - a, dv(s.positions[t.v[2]]) - a);
    double l = dlen(c);
    normal[i] = l > 0 ? DVec{c.x / l, c.y / l, c.z / l} : DVec{0, 0, 1};
  }
  using Key = std::tuple<uint32_t, uint32_t, uint32_t>;
  auto key = [&](uint32_t v) {
    Vec3 p = s.positions[v];
    return Key{std::bit_cast<uint32_t>(p.x), std::bit_cast<uint32_t>(p.y),
               std::bit_cast<uint32_t>(p.z)};
  };
  UnionFind uf(n);
  std::map<std::pair<Key, Key>, uint32_t> edges;
  for (size_t i = 0; i < n; ++i) {
    const Triangle& t = s.triangles[tris[i]];
    for (int e = 0; e < 3; ++e) {
      Key a = key(t.v[e]), b = key(t.v[(e + 1) % 3]);
      auto [it, fresh] = edges.emplace(std::minmax(a, b), uint32_t(i));
      if (!fresh && ddot(normal[it->second], normal[i]) > 1 - 1e-4)
        uf.join(it->second, uint32_t(i));
    }
  }
  std::vector<Chart> charts;
  std::vector<int> chart_of(n, -1);
  for (size_t i = 0; i < n; ++i) {
    uint32_t r = uf.find(uint32_t(i));
    if (chart_of[r] < 0) {
      chart_of[r] = int(charts.size());
      charts.emplace_back();
    }
    charts[size_t(chart_of[r])].tris.push_back(tris[i]);
  }
  // Each chart's plane: the area-weighted mean normal.
  for (Chart& c : charts) {
    DVec sum;
    for (uint32_t ti : c.tris) {
      const Triangle& t = s.triangles[ti];
      DVec a = dv(s.positions[t.v[0]]);
      DVec cr = dcross(dv(s.positions[t.v[1]]) - a, dv(s.positions[t.v[2]]) - a);
      sum = {sum.x + cr.x, sum.y + cr.y, sum.z + cr.z};
    }
    double l = dlen(sum);
    Vec3 nrm = l > 0 ? Vec3(float(sum.x / l), float(sum.y / l), float(sum.z / l)) : Vec3(0, 0, 1);
    c.frame = Frame(nrm);
    c.origin = dv(s.positions[s.triangles[c.tris[0]].v[0]]);
  }
  return charts;
}

/// Lays out charts at `tpm` texels per metre (sizes only).
void size_charts(const SceneData& s, std::vector<Chart>& charts, double tpm, int pad) {
  for (Chart& c : charts) {
    double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
    for (uint32_t ti : c.tris)
      for (uint32_t v : s.triangles[ti].v) {
        DVec d = dv(s.positions[v]) - c.origin;
        double x = ddot(d, dv(c.frame.s)), y = ddot(d, dv(c.frame.t));
        lo_x = std::min(lo_x, x);
        lo_y = std::min(lo_y, y);
        hi_x = std::max(hi_x, x);
        hi_y = std::max(hi_y, y);
      }
    c.min_x = lo_x;
    c.min_y = lo_y;
    // A chart covers at least one texel; the 1e-6 keeps exact multiples from adding a column.
    auto texels = [&](double extent) {
      return int(std::clamp(std::ceil(extent * tpm - 1e-6), 1.0, 1e7));
    };
    c.w = texels(hi_x - lo_x) + 2 * pad;
    c.h = texels(hi_y - lo_y) + 2 * pad;
  }
}

/// Shelf packing, tallest first; returns the grid's size.
std::pair<int, int> pack(std::vector<Chart>& charts) {
  std::vector<size_t> order(charts.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return charts[a].h > charts[b].h; });
  double area = 0;
  int widest = 1;
  for (const Chart& c : charts) {
    area += double(c.w) * c.h;
    widest = std::max(widest, c.w);
  }
  const int width = std::max(widest, int(std::ceil(std::sqrt(area * 1.1))));
  int x = 0, y = 0, shelf = 0;
  for (size_t i : order) {
    Chart& c = charts[i];
    if (x + c.w > width) {
      y += shelf;
      x = 0;
      shelf = 0;
    }
    c.x0 = x;
    c.y0 = y;
    x += c.w;
    shelf = std::max(shelf, c.h);
  }
  return {width, y + shelf};
}

/// build_atlas's steps, in order: triangles to meshes, each mesh's layout (its TEXCOORD_1 or
/// planar charts), the texel density and grid sizes, and the triangles' texel corners.
class AtlasBuilder {
 public:
  AtlasBuilder(const SceneData& s, const AtlasOptions& o) : s_(s), o_(o) {}

  LightmapAtlas build() {
    const double total_area = assign_triangles();
    choose_layouts();
    atlas_.texels_per_meter = float(fit_density(total_area));
    place_triangles();
    return std::move(atlas_);
  }

 private:
  /// The meshes (named), each triangle's mesh; a non-specular triangle joins its mesh's list
  /// and area, an ideal specular one (no photon is ever stored there) gets no chart. Returns
  /// the non-specular triangles' total area.
  double assign_triangles() {
    const size_t nt = s_.triangles.size();
    atlas_.tri_mesh.assign(nt, 0);
    atlas_.tri_chart.assign(nt, 0);
    atlas_.tri_texel.assign(nt, {});
    size_t mesh_count = s_.meshes.size();
    for (const Triangle& t : s_.triangles) mesh_count = std::max<size_t>(mesh_count, t.mesh + 1);
    atlas_.meshes.resize(mesh_count);
    for (size_t m = 0; m < mesh_count; ++m)
      atlas_.meshes[m].name =
          m < s_.meshes.size() ? s_.meshes[m].name : "mesh " + std::to_string(m);
    double total_area = 0;
    for (size_t i = 0; i < nt; ++i) {
      MeshAtlas& m = atlas_.meshes[s_.triangles[i].mesh];
      atlas_.tri_mesh[i] = s_.triangles[i].mesh;
      if (s_.materials[s_.triangles[i].material].is_specular()) {
        atlas_.tri_chart[i] = kNoChart;
        continue;
      }
      m.triangles.push_back(uint32_t(i));
      double a = world_area(s_, s_.triangles[i]);
      m.area += a;
      total_area += a;
    }
    return total_area;
  }

  /// A mesh keeps a usable TEXCOORD_1; otherwise it gets planar charts (and a note says why,
  /// when it had a TEXCOORD_1).
  void choose_layouts() {
    const size_t mesh_count = atlas_.meshes.size();
    uv_totals_.assign(mesh_count, 0);
    charts_.resize(mesh_count);
    for (size_t m = 0; m < mesh_count; ++m) {
      MeshAtlas& ma = atlas_.meshes[m];
      if (ma.triangles.empty()) continue;
      std::string why = uv1_problem(s_, ma.triangles, uv_totals_[m]);
      ma.from_uv1 = why.empty();
      if (!why.empty() && why != "no TEXCOORD_1")
        ma.note = ma.name + ": " + why + "; automatic charts are used";
    }
    for (size_t m = 0; m < mesh_count; ++m)
      if (!atlas_.meshes[m].from_uv1 && !atlas_.meshes[m].triangles.empty())
        charts_[m] = planar_charts(s_, atlas_.meshes[m].triangles);
  }

  /// Texel density: given, or the largest that keeps all grids within the budget. Sizes
  /// every grid at the density returned.
  double fit_density(double total_area) {
    double tpm = o_.texels_per_meter > 0
                     ? o_.texels_per_meter
                     : std::sqrt(double(o_.texel_budget) / std::max(total_area, 1e-30));
    mesh_tpm_.assign(atlas_.meshes.size(), 0);
    for (int attempt = 0;; ++attempt) {
      const uint64_t texels = size_grids(tpm);
      if (o_.texels_per_meter > 0 || texels <= o_.texel_budget || attempt >= 12) return tpm;
      tpm *= 0.99 * std::sqrt(double(o_.texel_budget) / double(texels));
    }
  }

  /// Every mesh's grid at `tpm` texels per metre; returns their texels.
  uint64_t size_grids(double tpm) {
    uint64_t texels = 0;
    for (size_t m = 0; m < atlas_.meshes.size(); ++m) {
      MeshAtlas& ma = atlas_.meshes[m];
      if (ma.triangles.empty()) {
        ma.width = ma.height = 0;
        continue;
      }
      mesh_tpm_[m] = ma.from_uv1 ? size_uv1_grid(m, tpm) : size_chart_grid(m, tpm);
      texels += uint64_t(ma.width) * ma.height;
    }
    return texels;
  }

  /// A TEXCOORD_1 mesh's square grid: its side such that the texture's texels have about
  /// `tpm` on the surface. Returns the density they have.
  double size_uv1_grid(size_t m, double tpm) {
    MeshAtlas& ma = atlas_.meshes[m];
    double side = tpm * std::sqrt(ma.area / uv_totals_[m]);
    ma.width = ma.height = int(std::clamp(std::ceil(side), 4.0, double(o_.max_resolution)));
    return ma.width * std::sqrt(uv_totals_[m] / ma.area);
  }

  /// A charted mesh's grid: its charts sized at `tpm` and packed; a grid above max_resolution
  /// lowers this mesh's density until it fits. Returns the density used.
  double size_chart_grid(size_t m, double tpm) {
    MeshAtlas& ma = atlas_.meshes[m];
    double t = tpm;
    for (int shrink = 0;; ++shrink) {
      size_charts(s_, charts_[m], t, o_.padding);
      auto [w, h] = pack(charts_[m]);
      ma.width = w;
      ma.height = h;
      if (w <= o_.max_resolution && h <= o_.max_resolution) return t;
      if (shrink > 30)  // charts at their one-texel minimum still do not fit
        throw std::invalid_argument("lightmaps: mesh " + ma.name + ": " +
                                    std::to_string(charts_[m].size()) + " charts do not fit a " +
                                    std::to_string(o_.max_resolution) +
                                    "-texel atlas; give the mesh a TEXCOORD_1 atlas");
      t *= 0.9 * double(o_.max_resolution) / std::max(w, h);
    }
  }

  /// Every triangle's chart (numbered across meshes) and texel corners.
  void place_triangles() {
    uint32_t chart_base = 0;
    for (size_t m = 0; m < atlas_.meshes.size(); ++m) {
      MeshAtlas& ma = atlas_.meshes[m];
      if (ma.triangles.empty()) continue;
      ma.charts = ma.from_uv1 ? place_uv1_mesh(ma, chart_base) : place_charted_mesh(m, chart_base);
      chart_base += ma.charts;
    }
  }

  /// Charts: triangles connected through shared vertices (a seam in TEXCOORD_1 is a split
  /// vertex); corners: TEXCOORD_1 times the grid's size. Returns the mesh's chart count.
  uint32_t place_uv1_mesh(const MeshAtlas& ma, uint32_t chart_base) {
    UnionFind uf(ma.triangles.size());
    std::map<uint32_t, uint32_t> vertex_tri;
    for (size_t i = 0; i < ma.triangles.size(); ++i)
      for (uint32_t v : s_.triangles[ma.triangles[i]].v) {
        auto [it, fresh] = vertex_tri.emplace(v, uint32_t(i));
        if (!fresh) uf.join(it->second, uint32_t(i));
      }
    std::map<uint32_t, uint32_t> ids;
    for (size_t i = 0; i < ma.triangles.size(); ++i) {
      uint32_t ti = ma.triangles[i];
      auto [it, fresh] = ids.emplace(uf.find(uint32_t(i)), uint32_t(ids.size()));
      atlas_.tri_chart[ti] = chart_base + it->second;
      for (int k = 0; k < 3; ++k) {
        Vec2 u = s_.uv1s[s_.triangles[ti].v[k]];
        atlas_.tri_texel[ti][k] = {clamp(u.x, 0, 1) * ma.width, clamp(u.y, 0, 1) * ma.height};
      }
    }
    return uint32_t(ids.size());
  }

  /// Corners: each chart's plane coordinates at the mesh's density, moved to the chart's
  /// place in the grid. Returns the mesh's chart count.
  uint32_t place_charted_mesh(size_t m, uint32_t chart_base) {
    const double t = mesh_tpm_[m];
    for (size_t c = 0; c < charts_[m].size(); ++c) {
      const Chart& ch = charts_[m][c];
      for (uint32_t ti : ch.tris) {
        atlas_.tri_chart[ti] = chart_base + uint32_t(c);
        for (int k = 0; k < 3; ++k) {
          DVec d = dv(s_.positions[s_.triangles[ti].v[k]]) - ch.origin;
          double x = (ddot(d, dv(ch.frame.s)) - ch.min_x) * t,
                 y = (ddot(d, dv(ch.frame.t)) - ch.min_y) * t;
          atlas_.tri_texel[ti][k] = {float(ch.x0 + o_.padding + x), float(ch.y0 + o_.padding + y)};
        }
      }
    }
    return uint32_t(charts_[m].size());
  }

  const SceneData& s_;
  const AtlasOptions& o_;
  LightmapAtlas atlas_;
  std::vector<double> uv_totals_;           // per mesh: its TEXCOORD_1 area
  std::vector<std::vector<Chart>> charts_;  // per charted mesh
  std::vector<double> mesh_tpm_;            // per mesh: the texel density its grid has
};

}  // namespace

LightmapAtlas build_atlas(const SceneData& s, const AtlasOptions& o) {
  o.validate();
  return AtlasBuilder(s, o).build();
}

}  // namespace caustic
