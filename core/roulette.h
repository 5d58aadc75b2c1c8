// Russian roulette: the one rule by which every random walk of Caustic ends (the path
// tracer's scalar and four-lane code, the light tracer, the photon mapper's eye and gather
// paths, photon shooting). A walk of worth x survives a bounce with probability
// q = survival_probability(x), and its weight is then divided by q, so the estimate stays
// unbiased. Which worth a walk is judged by is the caller's:
//   - radiance walks (from the eye): the throughput's largest channel times eta_scale (the
//     product of eta^2 over the refractions so far, which undoes the 1 / eta^2 a path picks
//     up inside a denser medium and gives back on leaving);
//   - importance walks (from the lights: photons, light paths): the bounce's own weight (its
//     albedo, Jensen's rule), so that a photon's power never grows.
// See docs/passes.md ("Russian roulette").
#pragma once

#include <optional>
#include <string_view>

#include "core/math.h"

namespace caustic {

/// How walks end. RussianRoulette is unbiased; Fractional stops a walk once its worth falls
/// below a threshold and loses (without compensation) the energy it would have carried
/// further: biased, kept for the bias-and-variance suite.
enum class Termination { RussianRoulette, Fractional };
Termination parse_termination(std::string_view name);  // "rr" | "fractional"; throws
std::string_view termination_name(Termination t);

/// Survival probability of a walk of worth x: min(x, 1), with std::min's choice on ties and
/// NaN (a NaN worth gives NaN, which never survives). Never capped below 1: a cap q_max < 1
/// makes a walk's weight grow by a / q_max per bounce on surfaces of albedo a, and the
/// estimator's variance infinite once a^2 > q_max (Caustic's old cap of 0.95, as Mitsuba
/// 3's, failed on albedo 0.99 furnaces). With min(x, 1) a radiance walk's weight times
/// eta_scale stays at most 1 and a photon's power never grows. A template, so that the
/// four-lane code (simd::F4, GCC vectors) runs the same rule lane by lane.
template <typename F>
inline F survival_probability(F worth) {
  const F one = F{} + 1.0f;
  return one < worth ? one : worth;
}

/// The safety stop of walks without a depth limit (--max-depth -1, the default): 65536
/// bounces. Russian roulette ends walks long before, unless nearly every bounce keeps all of
/// the walk's worth (albedo above about 0.9999 along the whole walk, where the exact
/// radiance is infinite or at least 10^4 times the emission).
inline constexpr int kMaxPathDepth = 65536;

/// Whether a walk with survival probability q goes on, given its roulette number u in [0, 1):
/// q > 0 and u < q (a template for the four-lane code too: there it is a lane mask).
template <typename F>
inline auto survives(F q, F u) {
  return (q > F{}) & (u < q);
}

/// The most ideal specular bounces in a row a walk may make: light in a lossless dielectric
/// whose facets trap it by total internal reflection (a glass cube with the camera inside)
/// bounces for ever at survival 1 and never reaches an emitter, so its contribution is 0
/// however long it is followed. A walk ends after this many delta bounces in a row; a walk that
/// would escape after more is vanishingly rare (each bounce of a real chain loses energy).
inline constexpr int kMaxSpecularChain = 1024;

/// Counts a walk's delta bounces in a row (reset by any other bounce); true when the walk
/// has made kMaxSpecularChain of them and must end.
inline bool specular_chain_ends(int& run, bool delta) {
  run = delta ? run + 1 : 0;
  return run >= kMaxSpecularChain;
}

/// Russian roulette for a radiance walk after a bounce: its worth is the throughput's largest
/// channel times eta_scale. `draw_u()` gives the roulette number and is called only when the
/// walk can survive at all (q > 0). The new throughput (beta / q), or nullopt when the walk
/// ends.
template <typename Draw>
inline std::optional<Color> radiance_roulette(Color beta, float eta_scale, Draw&& draw_u) {
  const float q = survival_probability(max_component(beta) * eta_scale);
  if (!(q > 0) || !survives(q, draw_u())) return std::nullopt;
  return beta / q;
}

/// Russian roulette for an importance walk (a photon, a light path) at a bounce of weight w
/// (the BSDF sample's weight with the adjoint shading-normal correction): its worth is w's
/// largest channel, Jensen's albedo rule. `draw_u()` is called only when 0 < q < 1. The
/// factor the walk's power is multiplied by (w / q: the power never grows), or nullopt.
template <typename Draw>
inline std::optional<Color> importance_roulette(Color w, Draw&& draw_u) {
  const float q = survival_probability(max_component(w));
  if (!(q > 0)) return std::nullopt;
  if (q < 1 && !survives(q, draw_u())) return std::nullopt;
  return w / q;
}

}  // namespace caustic
