// Four-lane float vectors (one SSE register; GCC vector extensions) for code that runs the
// same arithmetic for several paths at once, lane k = path k.
//
// Every operation rounds exactly as its scalar counterpart in core/math.h does (IEEE
// single-precision add, multiply, divide and sqrt, in the same order; min and max with
// std::min / std::max's choice of operand), so a lane's result is bit for bit what the
// scalar code computes for that path. Keep it that way: tests compare packets with paths
// traced alone.
#pragma once

#if defined(__SSE__)
#include <immintrin.h>
#endif

#include <cmath>
#include <cstdint>
#include <cstring>

#include "core/math.h"

namespace caustic::simd {

using F4 = float __attribute__((vector_size(16)));
using I4 = int32_t __attribute__((vector_size(16)));  // masks: -1 (true) or 0 per lane

inline F4 splat(float v) { return F4{v, v, v, v}; }
inline I4 splat_int(int32_t v) { return I4{v, v, v, v}; }
inline F4 load(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }
/// Stores only the lanes where m is true.
inline void store(float* p, F4 v, I4 m) { store(p, m ? v : load(p)); }

/// Lane k true when bit k of `bits` is set.
inline I4 mask_of(uint32_t bits) {
  return (splat_int(static_cast<int32_t>(bits)) & I4{1, 2, 4, 8}) != 0;
}
/// Bit k set when lane k of m is true.
inline uint32_t bits_of(I4 m) {
#if defined(__SSE__)
  return static_cast<uint32_t>(_mm_movemask_ps(reinterpret_cast<__m128>(m)));
#else
  return (m[0] < 0 ? 1u : 0u) | (m[1] < 0 ? 2u : 0u) | (m[2] < 0 ? 4u : 0u) | (m[3] < 0 ? 8u : 0u);
#endif
}

/// IEEE square root lane by lane (SSE's sqrtps, or std::sqrt per lane elsewhere: both are
/// correctly rounded, so the results are the same).
inline F4 sqrt(F4 v) {
#if defined(__SSE__)
  return reinterpret_cast<F4>(_mm_sqrt_ps(reinterpret_cast<__m128>(v)));
#else
  return F4{std::sqrt(v[0]), std::sqrt(v[1]), std::sqrt(v[2]), std::sqrt(v[3])};
#endif
}
inline F4 abs(F4 v) { return reinterpret_cast<F4>(reinterpret_cast<I4>(v) & 0x7fffffff); }
inline F4 neg(F4 v) {
  return reinterpret_cast<F4>(reinterpret_cast<I4>(v) ^ static_cast<int32_t>(0x80000000u));
}
/// std::min(a, b) and std::max(a, b) lane by lane (the same operand on ties and NaN).
inline F4 min(F4 a, F4 b) { return b < a ? b : a; }
inline F4 max(F4 a, F4 b) { return a < b ? b : a; }
/// std::copysign(1, v).
inline F4 sign_of(F4 v) {
  return reinterpret_cast<F4>((reinterpret_cast<I4>(v) & static_cast<int32_t>(0x80000000u)) |
                              reinterpret_cast<I4>(splat(1.0f)));
}
inline I4 is_finite(F4 v) { return abs(v) < splat(kInf); }

/// Four Vec3s, one per lane.
struct V3 {
  F4 x, y, z;
};
inline V3 load(const float* x, const float* y, const float* z) {
  return {load(x), load(y), load(z)};
}
inline void store(float* x, float* y, float* z, V3 v) {
  store(x, v.x);
  store(y, v.y);
  store(z, v.z);
}
inline void store(float* x, float* y, float* z, V3 v, I4 m) {
  store(x, v.x, m);
  store(y, v.y, m);
  store(z, v.z, m);
}
/// Four Vec3s, one per lane, read straight into vectors (not through lane-by-lane stores,
/// which a vector load just after them would wait for).
inline V3 gather(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return {F4{a.x, b.x, c.x, d.x}, F4{a.y, b.y, c.y, d.y}, F4{a.z, b.z, c.z, d.z}};
}
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, V3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline V3 operator*(V3 a, F4 s) { return {a.x * s, a.y * s, a.z * s}; }
inline V3 neg(V3 a) { return {neg(a.x), neg(a.y), neg(a.z)}; }
inline V3 abs(V3 a) { return {abs(a.x), abs(a.y), abs(a.z)}; }
inline V3 select(I4 m, V3 a, V3 b) { return {m ? a.x : b.x, m ? a.y : b.y, m ? a.z : b.z}; }
inline F4 dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
/// Vec3 / float: times the reciprocal, as core/math.h does.
inline V3 div(V3 a, F4 s) { return a * (splat(1.0f) / s); }
inline F4 max_component(V3 a) { return max(a.x, max(a.y, a.z)); }
inline I4 is_black(V3 c) { return (c.x <= 0) & (c.y <= 0) & (c.z <= 0); }

/// Frame(n) lane by lane (Duff et al. 2017, as core/math.h's Frame).
struct Frame4 {
  V3 s, t, n;
  explicit Frame4(V3 normal) : n(normal) {
    const F4 sign = sign_of(n.z);
    const F4 a = splat(-1.0f) / (sign + n.z);
    const F4 b = n.x * n.y * a;
    s = {1.0f + sign * n.x * n.x * a, sign * b, neg(sign) * n.x};
    t = {b, sign + n.y * n.y * a, neg(n.y)};
  }
  V3 to_local(V3 v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
  V3 to_world(V3 v) const { return s * v.x + t * v.y + n * v.z; }
};

}  // namespace caustic::simd
