// Density estimation on photon maps: radiance and irradiance estimates with Box / Cone /
// Gaussian filters, normal rejection and disc flattening, and precomputed radiance photons
// (Christensen 1999). Formulas and rules: docs/photon-maps.md.
//
//   L(x, wo) ~ sum_p f_r(x, wi_p, wo) Phi_p w(d_p) / (pi r^2)      (radiance_estimate)
//   E(x)     ~ sum_p Phi_p w(d_p) / (pi r^2)                        (irradiance_estimate)
//
// over the k photons nearest to x (in the flattened metric, after rejection); r is the
// distance to the (k+1)-th such photon, which fixes the radius and is not counted (this
// makes the estimate unbiased for a locally uniform density, for every filter), or
// max_radius when fewer than k+1 photons lie within it. r is never below
// kMinRadiusFraction * max_radius (all photons at one point: no division by zero).
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/bsdf.h"
#include "core/math.h"
#include "photon/photon_map.h"

namespace caustic {

enum class Filter : uint8_t {
  Box,       // w = 1
  Cone,      // Jensen: w = 1 - d / (k r), normalised by 1 / (1 - 2 / (3k))
  Gaussian,  // Jensen's shape (beta = 1.953), alpha normalised so that w integrates to 1
};
/// "box" | "cone" | "gaussian"; throws std::invalid_argument.
Filter parse_filter(std::string_view name);

/// The Gaussian filter's constants. Jensen's published alpha = 0.918 makes the filter
/// integrate to 0.531 over the disc (a 47% underestimate); we use the alpha for which the
/// integral is 1 (kGaussianAlpha, = 1.7284).
inline constexpr float kGaussianBeta = 1.953f;
inline constexpr float kJensenGaussianAlpha = 0.918f;
float gaussian_alpha();  // 1 / integral of the alpha = 1 shape over the unit disc (/ pi)

/// The radius used in pi r^2 is at least this fraction of EstimateOptions::max_radius.
inline constexpr float kMinRadiusFraction = 1e-3f;
/// f_r = eval / max(|cos theta_i|, kMinCos).
inline constexpr float kMinCos = 1e-4f;

struct EstimateOptions {
  size_t k = 50;            // photons in the estimate, >= 1
  float max_radius = 1.0f;  // search radius limit in scene units: finite, > 0
  Filter filter = Filter::Box;
  float cone_k = 1.1f;  // Jensen's cone constant, >= 1
  /// A photon is used only if its surface normal (turned to the side it arrived from) has
  /// dot(n_photon, n) >= normal_threshold. 0.9 = 25.8 degrees. In [-1, 1].
  float normal_threshold = 0.9f;
  /// Disc flattening: distances are measured as sqrt(|d|^2 + (flatten^2 - 1) (d.n)^2), so
  /// the search region is an ellipsoid of thickness r / flatten along n. >= 1 (1 = sphere).
  float flatten = 5.0f;
  bool exclude_direct = false;  // skip photons flagged photon_flags::kDirect
  /// Throws std::invalid_argument when a field is out of range.
  void validate() const;
};

/// The filter weight of a photon at SQUARED (flattened) distance d2 for a disc of SQUARED
/// radius r2, including the filter's normalisation: the mean of w over the disc is 1.
float filter_weight(const EstimateOptions& options, float d2, float r2);

/// The photons an estimate uses: the accepted k nearest in the flattened metric (index into
/// the map, dist2 = SQUARED flattened distance), sorted; radius2 = r^2 used in pi r^2.
struct GatherResult {
  std::span<const Neighbor> photons;
  float radius2 = 0;
};
/// Empty for an empty map or a non-finite / zero x or n. Throws on invalid options.
GatherResult gather_photons(const PhotonMap& map, PhotonQuery& query, Vec3 x, Vec3 n,
                            const EstimateOptions& options);

/// Reflected radiance at x toward wo (world space, unit, away from the surface). n is the
/// surface normal on the side of wo (used for rejection and flattening); frame is the
/// shading frame the BSDF is evaluated in (f_r = bsdf.eval(wo_l, wi_l) / |cos theta_i|).
/// Always finite; zero when nothing is found or x / n are not finite.
Color radiance_estimate(const PhotonMap& map, PhotonQuery& query, Vec3 x, Vec3 n, Vec3 wo,
                        const Bsdf& bsdf, const Frame& frame, const EstimateOptions& options);

/// Irradiance at x (W/m^2) on the side of n: the same estimate without the BRDF.
Color irradiance_estimate(const PhotonMap& map, PhotonQuery& query, Vec3 x, Vec3 n,
                          const EstimateOptions& options);

/// Precomputed irradiance at a deterministic subset of the global photons (Christensen 1999)
/// in its own kD-tree: what the final gather reads at its Lambertian ends. Each radiance
/// photon keeps the source photon's position, direction and flags, with its normal turned to
/// the side it arrived from, and holds the irradiance E (W/m^2) estimated there and the
/// squared radius of that estimate's disc.
class RadiancePhotons {
 public:
  RadiancePhotons() = default;
  /// Photon i of global.photons() is chosen when floor((i + 1) f) > floor(i f), i.e. an
  /// even stride along the map's Morton order; f in (0, 1]. Irradiance is estimated at the
  /// photon's position with its side normal and `options` (in parallel, TBB). Throws on
  /// invalid options or fraction.
  static RadiancePhotons build(const PhotonMap& global, float fraction = 0.25f,
                               const EstimateOptions& options = {});

  size_t size() const { return map_.size(); }
  bool empty() const { return map_.empty(); }
  const PhotonMap& map() const { return map_; }
  /// Irradiance (W/m^2) of radiance photon i (an index into map().photons()).
  Color irradiance(size_t i) const { return e_[i]; }
  /// Squared radius of radiance photon i's estimate.
  float radius2(size_t i) const { return radius2_[i]; }

  /// The nearest radiance photon within options.max_radius whose normal n_r has
  /// dot(n_r, n) >= options.normal_threshold (n unit) and whose estimate's disc contains x.
  /// Where no photon arrives near x (behind a wall) the nearest radiance photon may lie
  /// across the wall up to max_radius away; its own disc, set by the photons around it, is
  /// far smaller, which cuts such light leaks.
  std::optional<uint32_t> nearest(Vec3 x, Vec3 n) const;
  /// Its irradiance, or nullopt.
  std::optional<Color> lookup(Vec3 x, Vec3 n) const;
  /// The irradiance of the nearest of the (up to kVisibleCandidates) nearest covering radiance
  /// photons for which `visible(index)` holds, or nullopt: a photon on the far side of a wall
  /// does not light x (light leaks through walls thinner than the search radius).
  static constexpr size_t kVisibleCandidates = 4;
  template <typename Visible>
  std::optional<Color> lookup_visible(Vec3 x, Vec3 n, Visible visible) const {
    for (uint32_t i : nearest_candidates(x, n))
      if (visible(i)) return e_[i];
    return std::nullopt;
  }

 private:
  /// Up to K photon indices, nearest first.
  template <size_t K>
  struct Nearest {
    std::array<uint32_t, K> index{};
    size_t count = 0;
    const uint32_t* begin() const { return index.data(); }
    const uint32_t* end() const { return index.data() + count; }
  };
  /// The up to kVisibleCandidates nearest covering radiance photons.
  Nearest<kVisibleCandidates> nearest_candidates(Vec3 x, Vec3 n) const;

  PhotonMap map_;
  std::vector<Color> e_;
  std::vector<float> radius2_;
  float max_radius_ = 1.0f, normal_threshold_ = 0.9f;
};

}  // namespace caustic
