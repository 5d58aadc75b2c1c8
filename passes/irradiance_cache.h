// Ward's irradiance cache (Ward, Rubinstein and Clear 1988) with translation and rotation
// gradients (Ward and Heckbert 1992), record radii clamped to pixel footprints and neighbour
// clamping (Krivanek et al. 2006), in an octree. Used by the photon-map gathering pass to
// interpolate final-gathered irradiance at diffuse points. See docs/irradiance-cache.md.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/math.h"

namespace caustic {

struct CacheOptions {
  float accuracy = 0.25f;   // Ward's a: a record is used where its weight w > 1/a
  float min_pixels = 4.0f;  // record radius clamp, in pixel footprints at the record
  float max_pixels = 40.0f;
  bool neighbor_clamping = true;
  bool gradients = true;  // use translation and rotation gradients when interpolating
  /// The overture's grids (passes/cache_overture.h): pixel strides coarsest, /2, ..., finest.
  int coarsest_stride = 16;
  int finest_stride = 1;
  /// Throws std::invalid_argument when out of range.
  void validate() const;
};

/// One cached irradiance value with its validity radius and gradients (world space).
struct CacheRecord {
  Vec3 p, n;
  Color e;          // irradiance, W/m^2
  float r = 0;      // validity radius: harmonic mean distance, clamped
  Color grad_t[3];  // dE/dx, dE/dy, dE/dz (translation)
  Color grad_r[3];  // rotation gradient: E(n') ~ e + sum_i (n x n')_i grad_r[i]
};

/// Final-gather samples over the cosine-stratified hemisphere of a frame: stratum (j, k),
/// j < M in theta (sin^2 theta uniform), k < N in phi; index j * N + k.
struct HemisphereGather {
  int m = 0, n = 0;
  std::vector<Vec3> local_dirs;  // sampled direction in each stratum (frame-local, +z up)
  std::vector<Color> radiance;   // incoming radiance along it
  std::vector<float> distance;   // hit distance (kInf for misses)
};

/// Stratified cosine-weighted directions for an m x n gather from two jitter values per
/// stratum (u in [0,1)^2 each, m * n of them).
std::vector<Vec3> stratified_gather_directions(int m, int n, std::span<const Vec2> jitter);

/// Irradiance, harmonic mean distance and Ward-Heckbert gradients of a gather at p with
/// `frame` (frame.n = surface normal). The radius is clamped to [min_pixels, max_pixels] x
/// pixel_footprint (the world-space width of a pixel at p).
CacheRecord make_record(Vec3 p, const Frame& frame, const HemisphereGather& gather,
                        float pixel_footprint, const CacheOptions& options);

class IrradianceCache {
 public:
  /// `bounds`: the scene's bounds (records outside are still stored, at the root).
  IrradianceCache(Bounds bounds, CacheOptions options = {});
  // Out of line: Node is defined in the .cpp.
  IrradianceCache(const IrradianceCache&);
  IrradianceCache(IrradianceCache&&) noexcept;
  IrradianceCache& operator=(const IrradianceCache&);
  IrradianceCache& operator=(IrradianceCache&&) noexcept;
  ~IrradianceCache();

  /// Interpolated irradiance at (p, n) from the records whose Ward weight exceeds 1/a, or
  /// nullopt when there are none. Thread-safe with other lookups (not with insert).
  std::optional<Color> interpolate(Vec3 p, Vec3 n) const;
  /// Whether interpolate would succeed (cheaper: stops at the first usable record).
  bool covered(Vec3 p, Vec3 n) const;
  /// Same as interpolate, by scanning every record instead of the octree (the reference the
  /// tests and the bench compare the octree with).
  std::optional<Color> interpolate_scan(Vec3 p, Vec3 n) const;
  /// Adds records in the given order (deterministic), applying neighbour clamping. Not
  /// thread-safe: callers gather records in parallel and insert them in a fixed order.
  /// Throws std::invalid_argument, inserting nothing of the batch, on a record whose position
  /// or normal is non-finite or whose normal is zero (normals are normalised on insertion).
  void insert(std::span<const CacheRecord> records);

  size_t size() const { return records_.size(); }
  std::span<const CacheRecord> records() const { return records_; }
  const CacheOptions& options() const { return options_; }

 private:
  struct Node;
  CacheOptions options_;
  std::vector<CacheRecord> records_;
  std::vector<Node> nodes_;        // octree, root = nodes_[0]
  std::vector<uint32_t> node_of_;  // node holding each record (records_[i] in nodes_[node_of_[i]])
  Bounds bounds_;
};

}  // namespace caustic
