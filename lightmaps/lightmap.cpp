// Lightmaps: texel areas, baking, the validity mask, dilation and lookups (see
// lightmaps/lightmap.h and docs/lightmaps.md).
#include "lightmaps/lightmap.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>

#include "core/stats.h"

namespace caustic {

void LightmapOptions::validate() const {
  atlas.validate();
  if (!(min_coverage > 0 && min_coverage <= 1))
    throw std::invalid_argument("lightmap min coverage must be in (0, 1]");
  if (dilation < 1 || dilation > 64)
    throw std::invalid_argument("lightmap dilation must be in 1..64 texels");
  if (filter_radius < 0 || filter_radius > 8)
    throw std::invalid_argument("lightmap filter radius must be in 0..8 texels");
}

namespace {

struct P2 {
  double x = 0, y = 0;
};

/// Area and centroid of the part of triangle (a, b, c) inside texel square [x, x+1] x [y, y+1]
/// (texel units): Sutherland-Hodgman clipping against the square's four sides.
struct Piece {
  double area = 0;
  P2 centroid;
};
Piece clip_to_texel(const std::array<P2, 3>& tri, int x, int y) {
  std::array<P2, 10> buf_a, buf_b;
  int n = 3;
  for (int i = 0; i < 3; ++i) buf_a[size_t(i)] = tri[size_t(i)];
  P2* in = buf_a.data();
  P2* out = buf_b.data();
  // Keep the side where s * (coordinate - bound) >= 0.
  const double bounds[4] = {double(x), double(x + 1), double(y), double(y + 1)};
  for (int side = 0; side < 4 && n > 0; ++side) {
    const bool use_x = side < 2;
    const double bound = bounds[side], s = side % 2 == 0 ? 1.0 : -1.0;
    auto dist = [&](P2 p) { return s * ((use_x ? p.x : p.y) - bound); };
    int m = 0;
    for (int i = 0; i < n; ++i) {
      P2 a = in[i], b = in[(i + 1) % n];
      double da = dist(a), db = dist(b);
      if (da >= 0) out[m++] = a;
      if ((da >= 0) != (db >= 0)) {
        double t = da / (da - db);
        out[m++] = {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)};
      }
    }
    std::swap(in, out);
    n = m;
  }
  Piece piece;
  if (n < 3) return piece;
  double a2 = 0, cx = 0, cy = 0;
  for (int i = 0; i < n; ++i) {
    P2 p = in[i], q = in[(i + 1) % n];
    double c = p.x * q.y - q.x * p.y;
    a2 += c;
    cx += (p.x + q.x) * c;
    cy += (p.y + q.y) * c;
  }
  piece.area = std::fabs(a2) * 0.5;
  if (a2 != 0) piece.centroid = {cx / (3 * a2), cy / (3 * a2)};
  return piece;
}

/// Calls f(texel index, piece) for every texel the triangle overlaps with positive area.
template <typename F>
void for_each_piece(const LightmapGrid& g, const std::array<Vec2, 3>& t, F&& f) {
  std::array<P2, 3> tri = {P2{t[0].x, t[0].y}, P2{t[1].x, t[1].y}, P2{t[2].x, t[2].y}};
  double lo_x = std::min({tri[0].x, tri[1].x, tri[2].x}),
         hi_x = std::max({tri[0].x, tri[1].x, tri[2].x});
  double lo_y = std::min({tri[0].y, tri[1].y, tri[2].y}),
         hi_y = std::max({tri[0].y, tri[1].y, tri[2].y});
  int x0 = std::max(0, int(std::floor(lo_x))), x1 = std::min(g.width - 1, int(std::floor(hi_x)));
  int y0 = std::max(0, int(std::floor(lo_y))), y1 = std::min(g.height - 1, int(std::floor(hi_y)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      Piece p = clip_to_texel(tri, x, y);
      if (p.area > 0) f(g.index(x, y), p);
    }
}

double texel_area(const std::array<Vec2, 3>& t) {
  return 0.5 * std::fabs((double(t[1].x) - t[0].x) * (double(t[2].y) - t[0].y) -
                         (double(t[2].x) - t[0].x) * (double(t[1].y) - t[0].y));
}

Vec2 texel_point(const std::array<Vec2, 3>& t, float b1, float b2) {
  float b0 = 1 - b1 - b2;
  return {b0 * t[0].x + b1 * t[1].x + b2 * t[2].x, b0 * t[0].y + b1 * t[1].y + b2 * t[2].y};
}

/// Unit geometric normals (counter-clockwise) of the scene's triangles, (0, 0, 1) for degenerate
/// ones.
std::vector<Vec3> geometric_normals(const SceneData& scene) {
  const size_t nt = scene.triangles.size();
  std::vector<Vec3> ng(nt);
  for (size_t i = 0; i < nt; ++i) {
    const Triangle& t = scene.triangles[i];
    Vec3 a = scene.positions[t.v[0]];
    Vec3 c = cross(scene.positions[t.v[1]] - a, scene.positions[t.v[2]] - a);
    float l = length(c);
    ng[i] = l > 0 && std::isfinite(l) ? c / l : Vec3(0, 0, 1);
  }
  return ng;
}

/// A mesh's grid before coverage: no area, no owner, every texel its own target, empty.
LightmapGrid empty_grid(const MeshAtlas& ma) {
  LightmapGrid g;
  g.width = ma.width;
  g.height = ma.height;
  const size_t n = size_t(g.width) * size_t(g.height);
  g.area.assign(n, 0);
  g.region_area.assign(n, 0);
  g.owner.assign(n, -1);
  g.target.resize(n);
  for (size_t i = 0; i < n; ++i) g.target[i] = uint32_t(i);
  g.state.assign(n, texel_state::kEmpty);
  for (auto& v : g.value) v.assign(n, Color());
  return g;
}

/// The mesh's triangles by chart (ascending, stable), so that each chart's coverage is summed on
/// its own.
std::vector<uint32_t> triangles_by_chart(const LightmapAtlas& atlas, const MeshAtlas& ma) {
  std::vector<uint32_t> tris = ma.triangles;
  std::stable_sort(tris.begin(), tris.end(),
                   [&](uint32_t a, uint32_t b) { return atlas.tri_chart[a] < atlas.tri_chart[b]; });
  return tris;
}

/// Pass 1: each texel's owner, the chart covering most of it (ties: the lower chart; -1: none).
/// `tris` are sorted by chart.
std::vector<int32_t> texel_owners(const LightmapGrid& g, const LightmapAtlas& atlas,
                                  const std::vector<uint32_t>& tris) {
  std::vector<int32_t> owner = g.owner;
  std::vector<double> best(owner.size(), 0);
  std::map<size_t, double> cover;
  for (size_t i = 0; i < tris.size();) {
    const uint32_t chart = atlas.tri_chart[tris[i]];
    cover.clear();
    for (; i < tris.size() && atlas.tri_chart[tris[i]] == chart; ++i)
      for_each_piece(g, atlas.tri_texel[tris[i]],
                     [&](size_t t, const Piece& p) { cover[t] += p.area; });
    for (const auto& [t, a] : cover)
      if (a > best[t]) {
        best[t] = a;
        owner[t] = int32_t(chart);
      }
  }
  return owner;
}

/// World-space area (m^2) of triangle `ti`.
double world_area(const SceneData& scene, uint32_t ti) {
  return 0.5 * length(cross(scene.positions[scene.triangles[ti].v[1]] -
                                scene.positions[scene.triangles[ti].v[0]],
                            scene.positions[scene.triangles[ti].v[2]] -
                                scene.positions[scene.triangles[ti].v[0]]));
}

/// Each chart's best-covered texel (by `own`, the lowest index on ties).
std::map<int32_t, size_t> best_covered(const LightmapGrid& g, const std::vector<double>& own) {
  std::map<int32_t, size_t> chart_best;
  for (size_t t = 0; t < own.size(); ++t) {
    if (g.owner[t] < 0) continue;
    auto [it, fresh] = chart_best.emplace(g.owner[t], t);
    if (!fresh && own[t] > own[it->second]) it->second = t;
  }
  return chart_best;
}

/// The best-covered valid texel of texel (x, y)'s chart within 3 texels (the nearest ring that
/// has one), if any.
std::optional<size_t> pool_target(const LightmapGrid& g, const std::vector<double>& own, int x,
                                  int y) {
  const size_t t = g.index(x, y);
  std::optional<size_t> pick;
  for (int r = 1; r <= 3 && !pick; ++r)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= g.width || ny >= g.height) continue;
        size_t u = g.index(nx, ny);
        if (g.owner[u] != g.owner[t] || g.state[u] != texel_state::kValid) continue;
        if (!pick || own[u] > own[*pick]) pick = u;
      }
  return pick;
}

/// Validity: a texel covering at least min_coverage of itself (and each chart's best-covered
/// texel) keeps its own estimate; the others pool with their best-covered valid neighbour.
/// Then each valid texel's region area.
void mark_validity(LightmapGrid& g, const std::vector<double>& own, double min_coverage) {
  const size_t n = own.size();
  std::map<int32_t, size_t> chart_best = best_covered(g, own);
  for (size_t t = 0; t < n; ++t)
    if (g.owner[t] >= 0 && (own[t] >= min_coverage || chart_best[g.owner[t]] == t))
      g.state[t] = texel_state::kValid;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t t = g.index(x, y);
      if (g.owner[t] < 0 || g.state[t] == texel_state::kValid) continue;
      if (std::optional<size_t> pick = pool_target(g, own, x, y)) {
        g.state[t] = texel_state::kMerged;
        g.target[t] = uint32_t(*pick);
      } else {
        g.state[t] = texel_state::kValid;  // an isolated sliver: its own (noisy) estimate
      }
    }
  for (size_t t = 0; t < n; ++t)
    if (g.owner[t] >= 0) g.region_area[g.target[t]] += g.area[t];
}

/// Adds photon `p`'s power to its texel's slot of 12 (side * 2 + layer, then RGB): the full
/// layer always, the indirect one when the photon is neither direct nor caustic.
void add_power(double* slot, const Photon& p, int side) {
  const bool indirect = !(p.flags & (photon_flags::kDirect | photon_flags::kCaustic));
  for (int c = 0; c < 3; ++c) {
    slot[(side * 2 + 0) * 3 + c] += p.power[c];
    if (indirect) slot[(side * 2 + 1) * 3 + c] += p.power[c];
  }
}

/// Sums into `filtered` (12 per texel) the power of the valid texels of texel (x, y)'s chart
/// within r texels; returns their region area.
double filter_window(const LightmapGrid& g, const std::vector<double>& power,
                     std::vector<double>& filtered, int x, int y, int r) {
  const size_t t = g.index(x, y);
  double a = 0;
  for (int v = std::max(0, y - r); v <= std::min(g.height - 1, y + r); ++v)
    for (int u = std::max(0, x - r); u <= std::min(g.width - 1, x + r); ++u) {
      const size_t w = g.index(u, v);
      if (g.state[w] != texel_state::kValid || g.owner[w] != g.owner[t]) continue;
      a += g.region_area[w];
      for (int k = 0; k < 12; ++k) filtered[t * 12 + size_t(k)] += power[w * 12 + size_t(k)];
    }
  return a;
}

/// Box filter within each chart: power and area summed over the valid texels in reach, rescaled
/// so that dividing by the texel's own region area gives power / window area.
std::vector<double> box_filter(const LightmapGrid& g, const std::vector<double>& power, int r) {
  std::vector<double> filtered(power.size(), 0.0);
  std::vector<double> area(g.area.size(), 0.0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t t = g.index(x, y);
      if (g.state[t] != texel_state::kValid) continue;
      area[t] = filter_window(g, power, filtered, x, y, r);
    }
  for (size_t t = 0; t < g.area.size(); ++t)
    if (area[t] > 0)
      for (int k = 0; k < 12; ++k) filtered[t * 12 + size_t(k)] *= g.region_area[t] / area[t];
  return filtered;
}

/// The four irradiance layers of valid texel t: power (12 per texel) over its region area,
/// non-finite values as black.
void set_texel_irradiance(LightmapGrid& g, const std::vector<double>& power, size_t t) {
  const double a = g.region_area[t];
  for (int l = 0; l < 4; ++l) {
    Color e;
    if (a > 0)
      for (int c = 0; c < 3; ++c) e[c] = float(power[t * 12 + size_t(l) * 3 + size_t(c)] / a);
    g.value[l][t] = is_finite(e) ? e : Color();
  }
}

/// Turns power into irradiance: an earlier bake's dilation undone, valid texels by their
/// region area, merged ones copying their target.
void set_irradiance(LightmapGrid& g, const std::vector<double>& power) {
  const size_t n = g.area.size();
  for (auto& v : g.value) std::fill(v.begin(), v.end(), Color());
  for (size_t t = 0; t < n; ++t) {
    if (g.state[t] == texel_state::kDilated) {  // an earlier bake's dilation
      g.state[t] = texel_state::kEmpty;
      g.owner[t] = -1;
    }
    if (g.state[t] != texel_state::kValid) continue;
    set_texel_irradiance(g, power, t);
  }
  for (size_t t = 0; t < n; ++t)
    if (g.state[t] == texel_state::kMerged)
      for (auto& v : g.value) v[t] = v[g.target[t]];
}

/// A filled neighbour chart of an empty texel and how many of its 3x3 neighbours it fills.
struct DilationChoice {
  int32_t chart = -1;
  int count = 0;
};

/// How many filled texels of chart `chart` lie in texel (x, y)'s 3x3 neighbourhood (`filled` and
/// `owner`: the grid's state and owners before this dilation pass).
int neighbours_of_chart(const LightmapGrid& g, const std::vector<uint8_t>& filled,
                        const std::vector<int32_t>& owner, int x, int y, int32_t chart) {
  int c = 0;
  for (int ey = -1; ey <= 1; ++ey)
    for (int ex = -1; ex <= 1; ++ex) {
      int mx = x + ex, my = y + ey;
      if (mx < 0 || my < 0 || mx >= g.width || my >= g.height) continue;
      size_t w = g.index(mx, my);
      if (filled[w] != texel_state::kEmpty && owner[w] == chart) ++c;
    }
  return c;
}

/// The chart with most filled neighbours of texel (x, y) (ties: the lower chart; -1: none).
DilationChoice dilation_chart(const LightmapGrid& g, const std::vector<uint8_t>& before,
                              const std::vector<int32_t>& owner, int x, int y) {
  DilationChoice best;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= g.width || ny >= g.height) continue;
      size_t u = g.index(nx, ny);
      if (before[u] == texel_state::kEmpty) continue;
      int c = neighbours_of_chart(g, before, owner, x, y, owner[u]);
      if (c > best.count || (c == best.count && owner[u] < best.chart)) {
        best.count = c;
        best.chart = owner[u];
      }
    }
  return best;
}

/// Fills empty texel (x, y) with the mean of its neighbours of the chosen chart.
void dilate_texel(LightmapGrid& g, const std::vector<uint8_t>& before,
                  const std::vector<int32_t>& owner, int x, int y, DilationChoice choice) {
  Color sum[4];
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= g.width || ny >= g.height) continue;
      size_t u = g.index(nx, ny);
      if (before[u] == texel_state::kEmpty || owner[u] != choice.chart) continue;
      for (int l = 0; l < 4; ++l) sum[l] += g.value[l][u];
    }
  const size_t t = g.index(x, y);
  for (int l = 0; l < 4; ++l) g.value[l][t] = sum[l] / float(choice.count);
  g.owner[t] = choice.chart;
  g.state[t] = texel_state::kDilated;
}

/// Bilinear interpolation over texel centres at texel point p, restricted to filled texels of
/// `chart` and renormalised; nothing when the weights are degenerate.
std::optional<Color> bilinear(const LightmapGrid& g, const std::vector<Color>& v, int32_t chart,
                              Vec2 p) {
  const float fx = p.x - 0.5f, fy = p.y - 0.5f;
  const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
  const float wx = fx - x0, wy = fy - y0;
  Color sum;
  float wsum = 0;
  for (int dy = 0; dy <= 1; ++dy)
    for (int dx = 0; dx <= 1; ++dx) {
      int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= g.width || y >= g.height) continue;
      size_t t = g.index(x, y);
      if (g.owner[t] != chart || g.state[t] == texel_state::kEmpty) continue;
      float w = (dx ? wx : 1 - wx) * (dy ? wy : 1 - wy);
      sum += v[t] * w;
      wsum += w;
    }
  if (wsum > 1e-6f) return sum / wsum;
  return std::nullopt;
}

}  // namespace

std::optional<size_t> Lightmaps::home(const LightmapGrid& g, int32_t chart, Vec2 p) const {
  const int cx = std::clamp(int(std::floor(p.x)), 0, g.width - 1);
  const int cy = std::clamp(int(std::floor(p.y)), 0, g.height - 1);
  if (g.owner[g.index(cx, cy)] == chart) return g.index(cx, cy);
  // On a chart's border (or a texel another chart owns): the nearest texel of this chart.
  std::optional<size_t> best;
  float best_d = kInf;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      int x = cx + dx, y = cy + dy;
      if (x < 0 || y < 0 || x >= g.width || y >= g.height || g.owner[g.index(x, y)] != chart)
        continue;
      float d = sqr(x + 0.5f - p.x) + sqr(y + 0.5f - p.y);
      if (d < best_d) {
        best_d = d;
        best = g.index(x, y);
      }
    }
  return best;
}

Lightmaps::Lightmaps(const SceneData& scene, const LightmapOptions& options) : options_(options) {
  options.validate();
  atlas_ = build_atlas(scene, options.atlas);
  tri_ng_ = geometric_normals(scene);
  grids_.resize(atlas_.meshes.size());
  for (size_t m = 0; m < atlas_.meshes.size(); ++m) {
    const MeshAtlas& ma = atlas_.meshes[m];
    LightmapGrid& g = grids_[m];
    g = empty_grid(ma);
    const size_t n = g.area.size();
    if (n == 0) continue;

    const std::vector<uint32_t> tris = triangles_by_chart(atlas_, ma);
    g.owner = texel_owners(g, atlas_, tris);
    // Pass 2: surface area, each piece to the texel of its own chart that receives its photons.
    std::vector<double> area(n, 0), own(n, 0);
    for (uint32_t ti : tris) {
      const int32_t chart = int32_t(atlas_.tri_chart[ti]);
      const auto& tt = atlas_.tri_texel[ti];
      const double ta = texel_area(tt), wa = world_area(scene, ti);
      if (!(ta > 0) || !(wa > 0)) continue;
      const double ratio = wa / ta;  // m^2 per texel^2 on this triangle (the map is affine)
      for_each_piece(g, tt, [&](size_t t, const Piece& p) {
        std::optional<size_t> h = g.owner[t] == chart
                                      ? std::optional<size_t>(t)
                                      : home(g, chart, {float(p.centroid.x), float(p.centroid.y)});
        if (!h) h = t;  // no texel of its chart nearby: keep the area where it lies
        area[*h] += p.area * ratio;
        if (g.owner[t] == chart) own[t] += p.area;
      });
    }
    for (size_t t = 0; t < n; ++t) g.area[t] = float(area[t]);
    mark_validity(g, own, options.min_coverage);
  }
}

BakeStats Lightmaps::bake(std::span<const Photon> photons, std::span<const PhotonHit> hits) {
  if (hits.size() != photons.size())
    throw std::invalid_argument("bake: one hit record per photon is needed");
  Timer timer;
  BakeStats st;
  std::vector<std::vector<double>> power(grids_.size());
  for (size_t m = 0; m < grids_.size(); ++m) power[m].assign(grids_[m].area.size() * 12, 0.0);
  for (size_t i = 0; i < photons.size(); ++i) {
    const PhotonHit& h = hits[i];
    if (h.prim >= atlas_.tri_mesh.size()) {
      ++st.dropped;
      continue;
    }
    const uint32_t m = atlas_.tri_mesh[h.prim];
    const LightmapGrid& g = grids_[m];
    if (g.area.empty() || atlas_.tri_chart[h.prim] == kNoChart) {
      ++st.dropped;
      continue;
    }
    std::optional<size_t> t = home(g, int32_t(atlas_.tri_chart[h.prim]),
                                   texel_point(atlas_.tri_texel[h.prim], h.b1, h.b2));
    if (!t) {
      ++st.dropped;
      continue;
    }
    const size_t texel = g.target[*t];
    const Photon& p = photons[i];
    const int side = dot(p.direction.decode_unnormalized(), tri_ng_[h.prim]) >= 0 ? 0 : 1;
    add_power(&power[m][texel * 12], p, side);
    ++st.photons;
  }
  const int r = options_.filter_radius;
  for (size_t m = 0; m < grids_.size() && r > 0; ++m) power[m] = box_filter(grids_[m], power[m], r);
  for (size_t m = 0; m < grids_.size(); ++m) {
    set_irradiance(grids_[m], power[m]);
    dilate(grids_[m]);
  }
  st.seconds = timer.seconds();
  return st;
}

void Lightmaps::set_texels(const std::vector<std::array<std::vector<Color>, 4>>& values) {
  if (values.size() != grids_.size())
    throw std::invalid_argument("set_texels: one set of values per mesh is needed");
  for (size_t m = 0; m < grids_.size(); ++m) {
    LightmapGrid& g = grids_[m];
    for (size_t l = 0; l < 4; ++l)
      if (values[m][l].size() != g.area.size())
        throw std::invalid_argument("set_texels: one value per texel is needed");
    for (size_t t = 0; t < g.area.size(); ++t) {
      if (g.state[t] == texel_state::kDilated) {  // an earlier bake's dilation
        g.state[t] = texel_state::kEmpty;
        g.owner[t] = -1;
      }
      for (size_t l = 0; l < 4; ++l) {
        const Color v = values[m][l][t];
        g.value[l][t] = g.state[t] != texel_state::kEmpty && is_finite(v) ? v : Color();
      }
    }
    dilate(g);
  }
}

void Lightmaps::dilate(LightmapGrid& g) const {
  for (int pass = 0; pass < options_.dilation; ++pass) {
    const std::vector<uint8_t> before = g.state;
    const std::vector<int32_t> owner = g.owner;
    bool changed = false;
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        if (before[g.index(x, y)] != texel_state::kEmpty) continue;
        const DilationChoice choice = dilation_chart(g, before, owner, x, y);
        if (choice.chart < 0) continue;
        dilate_texel(g, before, owner, x, y, choice);
        changed = true;
      }
    if (!changed) break;
  }
}

Color Lightmaps::irradiance(uint32_t prim, float b1, float b2, Vec3 toward,
                            LightmapLayer layer) const {
  if (prim >= atlas_.tri_mesh.size()) return {};
  const LightmapGrid& g = grids_[atlas_.tri_mesh[prim]];
  if (g.area.empty()) return {};
  if (atlas_.tri_chart[prim] == kNoChart) return {};
  const int32_t chart = int32_t(atlas_.tri_chart[prim]);
  const int side = dot(toward, tri_ng_[prim]) >= 0 ? 0 : 1;
  const std::vector<Color>& v = g.value[side * 2 + int(layer)];
  const Vec2 p = texel_point(atlas_.tri_texel[prim], clamp(b1, 0, 1), clamp(b2, 0, 1));
  if (std::optional<Color> c = bilinear(g, v, chart, p)) return *c;
  // Degenerate weights (a point exactly between texels of other charts): the home texel.
  std::optional<size_t> t = home(g, chart, p);
  return t && g.state[*t] != texel_state::kEmpty ? v[*t] : Color();
}

double Lightmaps::bytes_per_texel() const {
  double bytes = 0;
  for (const LightmapGrid& g : grids_) {
    bytes += g.area.capacity() * sizeof(float) + g.region_area.capacity() * sizeof(float) +
             g.owner.capacity() * sizeof(int32_t) + g.target.capacity() * sizeof(uint32_t) +
             g.state.capacity() * sizeof(uint8_t);
    for (const auto& v : g.value) bytes += v.capacity() * sizeof(Color);
  }
  const uint64_t n = texels();
  return n ? bytes / double(n) : 0.0;
}

Image Lightmaps::image(size_t mesh) const {
  const LightmapGrid& g = grids_[mesh];
  Image im;
  im.width = g.width;
  im.height = g.height;
  im.channels = {
      "R",      "G",      "B",      "indirect.R",      "indirect.G",      "indirect.B",
      "back.R", "back.G", "back.B", "back_indirect.R", "back_indirect.G", "back_indirect.B",
      "area",   "valid"};
  const size_t nc = im.channels.size();
  im.pixels.assign(size_t(g.width) * size_t(g.height) * nc, 0.0f);
  const int order[4] = {0, 1, 2, 3};  // front full, front indirect, back full, back indirect
  for (size_t t = 0; t < g.area.size(); ++t) {
    float* px = &im.pixels[t * nc];
    for (int l = 0; l < 4; ++l)
      for (int c = 0; c < 3; ++c) px[l * 3 + c] = g.value[order[l]][t][c];
    px[12] = g.area[t];
    px[13] = g.state[t] == texel_state::kValid   ? 1.0f
             : g.state[t] == texel_state::kEmpty ? 0.0f
                                                 : 0.5f;
  }
  return im;
}

std::string lightmap_file_stem(size_t mesh, const std::string& name) {
  std::string clean;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_';
    clean += ok ? c : '_';
  }
  if (clean.size() > 64) clean.resize(64);
  return "lightmap-" + std::to_string(mesh) + (clean.empty() ? "" : "-" + clean);
}

}  // namespace caustic
