// Sample generators for Monte Carlo integration.
//
// Every sampler produces, for one (pixel, sample index) pair, a sequence of dimensions in
// [0,1). Integrators draw dimensions in a fixed order (see docs/sampling.md for the
// allocation), so no sequence dimension is reused within one path. `seek` jumps to a given
// dimension so that a path's bounce k always starts at the same dimension however many
// dimensions the previous bounce consumed.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "core/math.h"

namespace caustic {

enum class SamplerKind { Independent, Stratified, Halton, Hammersley, Sobol };

/// Parses "independent|stratified|halton|hammersley|sobol"; throws std::invalid_argument.
SamplerKind parse_sampler_kind(std::string_view name);
std::string_view sampler_kind_name(SamplerKind kind);

/// Dimension allocation shared by every integrator (documented in docs/sampling.md).
namespace dims {
inline constexpr uint32_t kPixel = 0;        // 2D: position inside the pixel
inline constexpr uint32_t kFirstBounce = 2;  // bounce k starts at kFirstBounce + k * kPerBounce
inline constexpr uint32_t kPerBounce = 8;
// Offsets inside one bounce:
inline constexpr uint32_t kLightChoice = 0;  // 1D: which light / emitter
inline constexpr uint32_t kLightPoint = 1;   // 2D: point on the light
inline constexpr uint32_t kBsdfLobe = 3;     // 1D: BSDF component
inline constexpr uint32_t kBsdfDir = 4;      // 2D: BSDF direction
inline constexpr uint32_t kRoulette = 6;     // 1D: Russian roulette
inline constexpr uint32_t kSpare = 7;        // 1D: free for the integrator
constexpr uint32_t bounce(uint32_t k) { return kFirstBounce + k * kPerBounce; }
}  // namespace dims

/// The numbers of one bounce's dimensions (all but kSpare), as Sampler::batch_bounce draws
/// them. The masks name groups of them; a group not asked for is left at 0.
struct BounceNumbers {
  static constexpr uint32_t kLight = 1;         // light_point (next-event estimation)
  static constexpr uint32_t kLobe = 2;          // lobe
  static constexpr uint32_t kDir = 4;           // dir
  static constexpr uint32_t kRoulette = 8;      // roulette
  static constexpr uint32_t kLightChoice = 16;  // light_choice (emission; NEE reuses light_point.x)
  static constexpr uint32_t kAll = 31;

  float light_choice = 0;  // kLightChoice
  Vec2 light_point;        // kLightPoint, kLightPoint + 1
  float lobe = 0;          // kBsdfLobe
  Vec2 dir;                // kBsdfDir, kBsdfDir + 1
  float roulette = 0;      // kRoulette
};

/// One sample of a pixel's sequence: what Sampler::start takes.
struct SampleId {
  uint32_t x = 0, y = 0;
  uint64_t index = 0;
};

class Sampler {
 public:
  virtual ~Sampler() = default;
  /// Starts sample `index` of pixel (px, py) at dimension 0. Indices may exceed the
  /// samples-per-pixel count given at creation (progressive rendering): samplers that need
  /// the count (stratified, Hammersley) then start a new, independently scrambled round.
  virtual void start(uint32_t px, uint32_t py, uint64_t index) = 0;
  /// Moves to dimension `dim` of the current sample.
  virtual void seek(uint32_t dim) = 0;
  virtual float next_1d() = 0;
  virtual Vec2 next_2d() = 0;
  /// The numbers of the bounce whose dimensions start at `bounce_dim` (dims::bounce(k)) for
  /// several samples at once: out[i] holds, for the groups in `want` (BounceNumbers::kLight
  /// ...), what start(ids[i]) and then seek and next_1d / next_2d at those dimensions would
  /// give, and 0 elsewhere. Afterwards the current sample is unspecified: start again before
  /// next_*. The base version does just that; the Sobol sampler computes the samples of a
  /// pixel and their dimensions together, in vector registers. out.size() >= ids.size().
  virtual void batch_bounce(std::span<const SampleId> ids, uint32_t bounce_dim,
                            std::span<BounceNumbers> out, uint32_t want = BounceNumbers::kAll);
  /// An independent copy with the same configuration (one per thread).
  virtual std::unique_ptr<Sampler> clone() const = 0;
};

/// `spp` is the number of samples per pixel per round (stratified, Hammersley); `seed`
/// decorrelates whole renders.
std::unique_ptr<Sampler> make_sampler(SamplerKind kind, uint64_t seed, uint32_t spp);

}  // namespace caustic
