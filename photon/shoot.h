// The shooting pass of Jensen's photon mapping: photons emitted from the lights in proportion
// to their power, traced through the scene with importance transport, and stored into the
// global, caustic and shadow maps according to their Heckbert path class. See docs/photons.md.
//
// Every map has its own low-discrepancy emission sequence (photon i of a map is sample i of
// one sampler, `start(0, 0, i)`), traced in fixed batches in parallel and merged in batch
// order, so the photon arrays are bit-identical for a given seed at any thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/roulette.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "core/stats.h"
#include "photon/photon.h"

namespace caustic {

/// The global map keeps at most this many photons per emitted path on average: where paths
/// are longer (albedo near 1), each D hit stores with probability kStoredPerPath / (photons
/// per path of the first wave), its power divided by that probability (unbiased).
inline constexpr double kStoredPerPath = 16;
struct ShootOptions {
  /// Targets of STORED photons per map; 0 = the map is not built. Emission stops after the
  /// first photon path at which the map holds at least its target, so a map ends with at
  /// least `target` photons (and fewer than target + the photons of one path).
  uint64_t global_photons = 0, caustic_photons = 0, shadow_photons = 0;
  /// Cap on emitted photon paths per map; 0 = 64 x that map's target. At most kMaxEmitted.
  uint64_t max_emitted = 0;
  Termination termination = Termination::RussianRoulette;
  /// Fractional: a path stops when max_component(power) / max_component(emitted power) falls
  /// below this; must lie in (0, 1).
  float fractional_threshold = 0.01f;
  /// The global map's thinning (kStoredPerPath): paths that would store more photons than this
  /// on average keep each with probability max_stored_per_path / (photons per path). 0: keep
  /// every photon.
  double max_stored_per_path = kStoredPerPath;
  /// Surface hits per path, at least 1 (the shadow map: surfaces crossed per emitted ray).
  int max_depth = kMaxPathDepth;
  SamplerKind sampler = SamplerKind::Sobol;
  uint64_t seed = 0;
  bool quiet = false;  // progress bar on stderr unless quiet
  /// Also record, for every stored global-map photon, the triangle and barycentrics it hit
  /// (PhotonSet::hits, parallel to photons): what lightmap baking needs. Costs 12 bytes per
  /// photon; the photons themselves are unchanged.
  bool record_hits = false;
};

/// Where a stored photon landed: triangle index and barycentrics (b1, b2) on it.
struct PhotonHit {
  uint32_t prim = 0;
  float b1 = 0, b2 = 0;
};

/// One map's photons. Photons are in emission order (path by path, hits in path order), and
/// each carries power = path flux / `emitted`, so the stored flux is an unbiased estimate.
struct PhotonSet {
  std::vector<Photon> photons;
  std::vector<PhotonHit>
      hits;  // parallel to photons with ShootOptions::record_hits (global map), else empty
  uint64_t emitted = 0;  // photon paths emitted for this map (the power's denominator)
  double seconds = 0;    // wall-clock time spent shooting this map
  std::string note;      // empty, or one line on why the map is empty, short or stopped early
};

struct ShootResult {
  PhotonSet global, caustic, shadow;
  Stats stats;  // photons.<map>.{emitted,stored,seconds,bytes,rays,nonfinite}, bytes per photon
};

inline constexpr uint64_t kMaxPhotonTarget = uint64_t(1) << 31;  // 64 GiB of photons
inline constexpr uint64_t kMaxEmitted = uint64_t(1) << 42;
/// Photon paths per batch: the unit of parallel work and of the stratified/Hammersley rounds.
inline constexpr uint32_t kPhotonBatch = 4096;

/// Shoots every requested map. Throws std::invalid_argument for invalid options.
ShootResult shoot_photons(const Scene& scene, const ShootOptions& options);

}  // namespace caustic
