// Photon maps: a std::vector<Photon> with an exact FLANN kD-tree over the positions, and
// queries through a reusable per-thread PhotonQuery (no allocation in steady state).
//
// Distances: every Neighbor::dist2 is a SQUARED Euclidean distance, computed in float as
// distance2(query, photon) below (the kD-tree uses the same arithmetic, so results match a
// brute-force scan bit for bit). Radii passed in are plain (not squared) distances; a photon
// at distance exactly max_radius / radius is included.
//
// Order: the map sorts its photons along a Morton (Z-order) curve when it is built, so
// indices refer to photons() of the map, not to the vector passed in. See docs/photon-maps.md.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/math.h"
#include "photon/photon.h"

namespace caustic {

/// One query result: index into PhotonMap::photons() and SQUARED distance to the query point.
struct Neighbor {
  uint32_t index = 0;
  float dist2 = 0;
};

/// Squared distance exactly as the kD-tree computes it: (dx*dx + dy*dy) + dz*dz in float.
inline float distance2(Vec3 a, Vec3 b) {
  float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

/// The search structure (the defaults are the winners of bench_photon_map; the others exist
/// so the benchmark can compare them).
enum class PhotonIndexKind : uint8_t {
  SingleTree,  // flann::KDTreeSingleIndex (exact, bucketed leaves)
  RandomTree,  // flann::KDTreeIndex, one tree, unlimited checks: NOT exact in FLANN 1.9.2 (bench
               // only)
};

struct PhotonMapOptions {
  PhotonIndexKind kind = PhotonIndexKind::SingleTree;
  int leaf_size = 48;       // KDTreeSingleIndex leaf_max_size (ignored by RandomTree)
  bool reorder = true;      // KDTreeSingleIndex copies positions into leaf order (12 B/photon)
  bool morton_sort = true;  // sort photons along a Z-order curve before building
  bool leaf_order = true;   // then store them in the tree's leaf order (SingleTree only)
};

class PhotonQuery;

/// The visitor of PhotonQuery::search: worst2 is a SQUARED distance bound.
class PhotonCollector {
 public:
  float worst2 = kInf;
  virtual void add(uint32_t index, float dist2) = 0;

 protected:
  ~PhotonCollector() = default;
};

class PhotonMap {
 public:
  PhotonMap();  // empty map: every query returns nothing
  explicit PhotonMap(std::vector<Photon> photons, const PhotonMapOptions& options = {});
  PhotonMap(PhotonMap&&) noexcept;
  PhotonMap& operator=(PhotonMap&&) noexcept;
  ~PhotonMap();

  size_t size() const { return photons_.size(); }
  bool empty() const { return photons_.empty(); }
  std::span<const Photon> photons() const { return photons_; }
  const Photon& operator[](size_t i) const { return photons_[i]; }
  const Bounds& bounds() const { return bounds_; }
  const PhotonMapOptions& options() const { return options_; }

  /// Bytes used by the search structure beyond the photon records themselves (tree nodes,
  /// FLANN's index and point-pointer arrays, the reordered position copy).
  size_t index_bytes() const;

 private:
  friend class PhotonQuery;
  struct Index;
  std::vector<Photon> photons_;
  Bounds bounds_;
  PhotonMapOptions options_;
  std::unique_ptr<Index> index_;
};

/// Per-thread query state: holds the result buffers, which grow to the largest query seen
/// and are reused (no allocation once warm). Not thread-safe itself: one per thread. Any
/// number of queries may run concurrently on one PhotonMap. A returned span stays valid
/// until the next query through the same PhotonQuery.
class PhotonQuery {
 public:
  /// The k nearest photons within max_radius (inclusive), sorted by (dist2, index). Fewer
  /// than k when the map is small or the radius binds; empty for a non-finite point.
  std::span<const Neighbor> knn(const PhotonMap& map, Vec3 p, size_t k, float max_radius = kInf);
  /// Every photon within `radius` (inclusive), sorted by (dist2, index).
  std::span<const Neighbor> radius(const PhotonMap& map, Vec3 p, float radius);

  /// A custom exact search: the tree calls collector.add(index, dist2) for every photon
  /// with dist2 < collector.worst2 that it reaches, pruning with worst2, which add() may
  /// shrink as it goes (kNN style). Correct for any collector whose own distance is >= the
  /// Euclidean one and which rejects photons at or beyond worst2.
  static void search(const PhotonMap& map, Vec3 p, PhotonCollector& collector);

  /// Scratch buffer for the estimators in photon/density.h.
  std::vector<Neighbor> scratch;

 private:
  std::vector<Neighbor> result_;
};

}  // namespace caustic
