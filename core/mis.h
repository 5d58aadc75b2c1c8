// Multiple importance sampling (Veach 1997): the power heuristic, in one place for the
// scalar code and the four-lane code (simd::F4) of the path tracer.
#pragma once

#include <cmath>

#include "core/simd.h"

namespace caustic {

namespace mis_detail {
inline bool finite(float v) { return std::isfinite(v); }
inline simd::I4 finite(simd::F4 v) { return simd::is_finite(v); }
}  // namespace mis_detail

/// The power heuristic's weight of a sample drawn with density pdf_a against one of density
/// pdf_b: a^2 / (a^2 + b^2); 0 when pdf_a is 0 or NaN, 1 when pdf_a^2 overflows.
template <typename F>
inline F power_heuristic(F pdf_a, F pdf_b) {
  const F a = pdf_a * pdf_a, b = pdf_b * pdf_b;
  return a > 0 ? (mis_detail::finite(a) ? a / (a + b) : F{} + 1.0f) : F{};
}

/// The power heuristic's term for a density ratio r = p_i / p_s, in a weight written as
/// 1 / sum_i (p_i / p_s)^2 (the recursive weights of the bidirectional methods): r^2.
template <typename F>
inline F power_heuristic_ratio(F r) {
  return r * r;
}

}  // namespace caustic
