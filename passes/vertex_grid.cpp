#include "passes/vertex_grid.h"

namespace caustic {

uint32_t LightVertexGrid::bucket(int64_t x, int64_t y, int64_t z) const {
  // Teschner et al.'s spatial hash (large primes, xor), folded to 64 bits: eight of these per
  // query, so cheaper than a full mix; collisions only cost distance tests.
  const uint64_t h = (static_cast<uint64_t>(x) * 73856093u) ^
                     (static_cast<uint64_t>(y) * 19349663u) ^
                     (static_cast<uint64_t>(z) * 83492791u);
  return static_cast<uint32_t>((h ^ (h >> 29)) % (starts_.size() - 1));
}

uint32_t LightVertexGrid::bucket_of(Vec3 p) const {
  const Vec3 q = (p - lo_) * inv_cell_;
  return bucket(static_cast<int64_t>(std::floor(q.x)), static_cast<int64_t>(std::floor(q.y)),
                static_cast<int64_t>(std::floor(q.z)));
}

void LightVertexGrid::build(std::span<const LightVertex> vertices, float radius) {
  vertices_ = vertices;
  radius_ = radius;
  order_.clear();
  positions_.clear();
  starts_.assign(std::max<size_t>(vertices.size(), 1) + 1, 0);
  if (vertices.empty()) return;
  Bounds bounds;
  for (const LightVertex& v : vertices)
    if (is_finite(v.p)) bounds.expand(v.p);
  lo_ = bounds.empty() ? Vec3() : bounds.lo;
  // Cells of 2 r; a radius so small that cell coordinates would leave int64 is widened (it
  // then only costs distance tests).
  const float extent = bounds.empty() ? 0.0f : max_component(bounds.extent());
  const float cell = std::max(2 * radius, extent * 1e-12f + 1e-30f);
  inv_cell_ = 1 / cell;
  std::vector<uint32_t> of(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) {
    // Non-finite positions (never produced, but cheap to exclude) go nowhere.
    of[i] = is_finite(vertices[i].p) ? bucket_of(vertices[i].p) : UINT32_MAX;
    if (of[i] != UINT32_MAX) ++starts_[of[i] + 1];
  }
  for (size_t b = 1; b < starts_.size(); ++b) starts_[b] += starts_[b - 1];
  order_.resize(starts_.back());
  std::vector<uint32_t> fill(starts_.begin(), starts_.end() - 1);
  for (size_t i = 0; i < vertices.size(); ++i)
    if (of[i] != UINT32_MAX) order_[fill[of[i]]++] = static_cast<uint32_t>(i);
  positions_.resize(order_.size());
  for (size_t k = 0; k < order_.size(); ++k) positions_[k] = vertices[order_[k]].p;
}

}  // namespace caustic
