// vcm's search structure for merging: a spatial hash grid of one iteration's light vertices
// with cells of twice the merging radius, so that a query sphere touches at most 2 x 2 x 2
// cells. Built by a counting sort (a cell's vertices keep their order, so queries visit them
// in a deterministic order) and queried without allocation. bench_bidir compares it with the
// photon maps' kD-tree (docs/bidirectional.md).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "passes/bidir.h"

namespace caustic {

class LightVertexGrid {
 public:
  LightVertexGrid() = default;
  /// Indexes `vertices` (which must outlive the grid's use) for queries of radius `radius`.
  void build(std::span<const LightVertex> vertices, float radius);

  float radius() const { return radius_; }
  std::span<const LightVertex> vertices() const { return vertices_; }
  size_t size() const { return vertices_.size(); }

  /// Calls visit(vertex, dist2) for every vertex within the radius of p (inclusive), each
  /// once, in a deterministic order.
  template <typename Visit>
  void query(Vec3 p, Visit&& visit) const {
    query_indices(p, [&](uint32_t i, float d2) { visit(vertices_[i], d2); });
  }

  /// The same with each vertex's index into the span given to build(), the vertex itself not
  /// read (merging picks among the candidates before it reads them: a vertex is 128 bytes
  /// somewhere in a large array, its position here is in a compact one).
  template <typename Visit>
  void query_indices(Vec3 p, Visit&& visit) const {
    if (vertices_.empty() || !is_finite(p)) return;
    const Vec3 q = (p - lo_) * inv_cell_ - Vec3(0.5f);
    const int64_t bx = static_cast<int64_t>(std::floor(q.x));
    const int64_t by = static_cast<int64_t>(std::floor(q.y));
    const int64_t bz = static_cast<int64_t>(std::floor(q.z));
    std::array<uint32_t, 8> buckets;
    int n = 0;
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          const uint32_t h = bucket(bx + dx, by + dy, bz + dz);
          bool seen = false;  // two cells may share a bucket: visit it once
          for (int i = 0; i < n; ++i) seen = seen || buckets[i] == h;
          if (!seen) buckets[n++] = h;
        }
    const float r2 = radius_ * radius_;
    for (int i = 0; i < n; ++i)
      for (uint32_t k = starts_[buckets[i]]; k < starts_[buckets[i] + 1]; ++k) {
        const Vec3 d = positions_[k] - p;  // positions in bucket order: one cache line for several
        const float d2 = dot(d, d);
        if (d2 <= r2) visit(order_[k], d2);
      }
  }

 private:
  uint32_t bucket(int64_t x, int64_t y, int64_t z) const;
  uint32_t bucket_of(Vec3 p) const;

  std::span<const LightVertex> vertices_;
  std::vector<uint32_t> order_;   // vertex indices, grouped by bucket
  std::vector<Vec3> positions_;   // their positions, in the same order
  std::vector<uint32_t> starts_;  // bucket b holds order_[starts_[b] .. starts_[b + 1])
  Vec3 lo_;
  float radius_ = 0, inv_cell_ = 1;
};

}  // namespace caustic
