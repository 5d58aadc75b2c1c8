// PCG32 (O'Neill 2014): small, fast, statistically good, with independent streams.
#pragma once

#include <cstdint>

#include "core/math.h"

namespace caustic {

class Pcg32 {
 public:
  explicit Pcg32(uint64_t seed = 0x853c49e6748fea9bULL, uint64_t stream = 0xda3e39cb94b95bdbULL) {
    set_seed(seed, stream);
  }
  void set_seed(uint64_t seed, uint64_t stream) {
    state_ = 0;
    inc_ = (stream << 1u) | 1u;
    next_u32();
    state_ += seed;
    next_u32();
  }
  uint32_t next_u32() {
    uint64_t old = state_;
    state_ = old * 6364136223846793005ULL + inc_;
    uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31));
  }
  /// Uniform in [0, 1), never 1.
  float next_float() { return static_cast<float>(next_u32() >> 8) * 0x1p-24f; }
  Vec2 next_2d() {
    float a = next_float();
    return {a, next_float()};
  }
  /// Uniform integer in [0, bound), unbiased.
  uint32_t bounded(uint32_t bound) {
    uint32_t threshold = (~bound + 1u) % bound;
    for (;;) {
      uint32_t r = next_u32();
      if (r >= threshold) return r % bound;
    }
  }
  /// Jumps the generator by `delta` steps in O(log delta).
  void advance(uint64_t delta) {
    uint64_t cur_mult = 6364136223846793005ULL, cur_plus = inc_, acc_mult = 1, acc_plus = 0;
    while (delta > 0) {
      if (delta & 1) {
        acc_mult *= cur_mult;
        acc_plus = acc_plus * cur_mult + cur_plus;
      }
      cur_plus = (cur_mult + 1) * cur_plus;
      cur_mult *= cur_mult;
      delta >>= 1;
    }
    state_ = acc_mult * state_ + acc_plus;
  }

 private:
  uint64_t state_ = 0, inc_ = 1;
};

/// 64-bit finaliser (splitmix64) for hashing seeds, pixel coordinates and indices together.
inline uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}
inline uint64_t hash_combine(uint64_t a, uint64_t b) {
  return mix64(a ^ (mix64(b) + 0x9e3779b97f4a7c15ULL));
}

}  // namespace caustic
