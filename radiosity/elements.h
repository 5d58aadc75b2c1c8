// Radiosity elements: the lightmap texels of the diffuse surfaces as patches. Every chart of
// the lightmap atlas (lightmaps/atlas.h) becomes a binary tree of cells: texel rectangles
// halved across their longer side down to single texels, the leaves. A cell knows its geometry
// exactly (the chart's triangles clipped to its rectangle, in world space), its area, a few
// quadrature points on the surface, its reflectance and its emission; each cell is two nodes,
// one per side of its surface. Above the charts, each mesh's chart roots are clustered into a
// balanced binary tree (charts in Morton order of their centroids), so that a curved mesh of
// many one-triangle charts has one root, not one per triangle. Ideal mirrors and glass have no
// texels, so they are no patches. See docs/radiosity.md.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/scene.h"
#include "lightmaps/lightmap.h"

namespace caustic::radiosity {

/// A convex polygon in world space: the part of one scene triangle inside a cell's texel
/// rectangle (a triangle clipped to a rectangle has at most 7 corners).
struct Piece {
  std::array<Vec3, 7> v;
  uint32_t count = 0;
  uint32_t triangle = 0;
  Vec3 normal;      // the triangle's unit geometric normal: the front side
  double area = 0;  // m^2
};

/// A point a cell is integrated at (its receiver quadrature, and an end of visibility rays):
/// on the surface, with its triangle's front normal and the area it stands for.
struct Point {
  Vec3 p, n;
  float weight = 0;  // m^2
  float error = 0;   // bound of p's distance from its triangle (ray origins are moved past it)
};

/// A texel rectangle of one chart (or a cluster of charts of one mesh), shared by the two
/// sides (nodes) of its surface.
struct Cell {
  int32_t parent = -1;
  std::array<int32_t, 2> child = {-1, -1};
  uint32_t chart = 0, mesh = 0;        // a cluster of charts: chart kNoChart
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // texels [x0, x1) x [y0, y1) of the mesh's grid
  uint32_t pieces_begin = 0, pieces_end = 0;
  uint32_t points_begin = 0, points_end = 0;
  double area = 0;     // m^2
  Color reflectance;   // area-weighted diffuse reflectance (glossy surfaces: their albedo)
  Color emission;      // exitance of the front side, W/m^2 (pi Le), area-weighted
  Vec3 normal;         // area-weighted front normal, unit (zero where it cancels)
  Vec3 plane_point;    // a point of the plane when planar
  Vec3 centroid;       // the area-weighted mean of its quadrature points
  Bounds bounds;       // of the pieces
  bool planar = true;  // every piece in one plane
  bool leaf() const { return child[0] < 0; }
};

/// Node n is cell n / 2 seen from side n % 2: side 0 is the front (where the triangles'
/// geometric normals point), side 1 the back.
inline uint32_t cell_of(uint32_t node) { return node >> 1; }
inline uint32_t side_of(uint32_t node) { return node & 1u; }
inline uint32_t node_of(uint32_t cell, uint32_t side) { return cell * 2 + side; }

/// Whether any triangle of the scene would be a patch (is neither an ideal mirror nor glass).
bool has_diffuse_surface(const SceneData& scene);

class Elements {
 public:
  /// The cells of every chart of `maps` (built on `scene`'s data). `points_per_side`: leaves
  /// are integrated at the centroids of the parts of a points_per_side^2 grid over the texel
  /// (1..4). Throws std::invalid_argument when no surface is a patch.
  Elements(const Scene& scene, const Lightmaps& maps, int points_per_side = 2);

  const std::vector<Cell>& cells() const { return cells_; }
  size_t nodes() const { return 2 * cells_.size(); }
  /// Root cells, one per mesh with patches (the root of its cluster tree), in mesh order.
  const std::vector<uint32_t>& roots() const { return roots_; }
  std::span<const Piece> pieces(uint32_t cell) const {
    const Cell& c = cells_[cell];
    return {pieces_.data() + c.pieces_begin, c.pieces_end - c.pieces_begin};
  }
  std::span<const Point> points(uint32_t cell) const {
    const Cell& c = cells_[cell];
    return {points_.data() + c.points_begin, c.points_end - c.points_begin};
  }
  size_t leaves() const { return leaves_; }
  double total_area() const { return total_area_; }
  /// Exitance emitted by a node's side (the front only), W/m^2.
  Color emission(uint32_t node) const {
    return side_of(node) == 0 ? cells_[cell_of(node)].emission : Color();
  }
  /// The unit normal of `side` at a point whose front normal is n.
  static Vec3 facing(Vec3 n, uint32_t side) { return side ? -n : n; }

 private:
  struct Builder;
  std::vector<Cell> cells_;
  std::vector<Piece> pieces_;
  std::vector<Point> points_;
  std::vector<uint32_t> roots_;
  size_t leaves_ = 0;
  double total_area_ = 0;
};

}  // namespace caustic::radiosity
