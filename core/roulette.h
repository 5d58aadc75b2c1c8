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

#include <string_view>

namespace caustic {

/// How walks end. RussianRoulette is unbiased; Fractional stops a walk once its worth falls
/// below a threshold and loses (without compensation) the energy it would have carried
/// further: biased, kept for the bias-and-variance suite.
enum class Termination { RussianRoulette, Fractional };
Termination parse_termination(std::string_view name);  // "rr" | "fractional"; throws
std::string_view termination_name(Termination t);

/// The most a radiance walk's survival probability can be.
inline constexpr float kRadianceSurvivalCap = 0.95f;
/// ... and an importance walk's (photons keep their power: survival = albedo).
inline constexpr float kImportanceSurvivalCap = 1.0f;

/// Survival probability of a walk of worth x: min(x, cap), with std::min's choice on ties and
/// NaN (a NaN worth gives NaN, which never survives). A template, so that the four-lane code
/// (simd::F4, GCC vectors) runs the same rule lane by lane.
template <typename F>
inline F survival_probability(F worth, float cap) {
  const F c = F{} + cap;
  return c < worth ? c : worth;
}

/// Whether a walk with survival probability q goes on, given its roulette number u in [0, 1):
/// q > 0 and u < q (a template for the four-lane code too: there it is a lane mask).
template <typename F>
inline auto survives(F q, F u) {
  return (q > F{}) & (u < q);
}

}  // namespace caustic
