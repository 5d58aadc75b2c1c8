// The five samplers of core/sampler.h. docs/sampling.md describes how each one randomises
// its points; the comments here concentrate on why the bit tricks are correct.
//
// Every value is computed from (seed, pixel, sample index, dimension) by integer hashing: no
// tables beyond the primes (and the 16-entry nibble tables of the SSSE3 bit reversal), no
// allocation, no virtual calls besides the Sampler interface itself (every class is final).
// Every sampler's values are pure functions of those four. The Sobol and independent samplers
// memoise what depends on the pixel only, which saves work but never changes a value.
#include "core/sampler.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/rng.h"

#if defined(__SSSE3__)
#include <tmmintrin.h>
#endif

namespace caustic {
namespace {

constexpr float kOneMinusEps = 0x1.fffffep-1f;  // largest float below 1

// Salts that separate the hash keys of different uses of one (pixel, dimension).
constexpr uint64_t kSalt2d = 0x8000000000000000ULL;
constexpr uint64_t kSaltX = 0x243f6a8885a308d3ULL;
constexpr uint64_t kSaltY = 0x13198a2e03707344ULL;
constexpr uint64_t kSaltOrder = 0xa4093822299f31d0ULL;
constexpr uint64_t kSaltRound = 0x082efa98ec4e6c89ULL;
constexpr uint64_t kLcgMul = 6364136223846793005ULL, kLcgAdd = 1442695040888963407ULL;

// ---------------------------------------------------------------------------------------
// Bit and hash tools
// ---------------------------------------------------------------------------------------

/// The top 24 bits of `bits` as a float in [0, 1).
inline float unit_float(uint32_t bits) { return static_cast<float>(bits >> 8) * 0x1p-24f; }
inline float unit_float(uint64_t hash) { return unit_float(static_cast<uint32_t>(hash >> 32)); }

/// Uniform integer in [0, n) from 32 random bits (multiply-high; bias below n / 2^32).
inline uint32_t scale_to(uint32_t bits, uint32_t n) {
  return static_cast<uint32_t>((static_cast<uint64_t>(bits) * n) >> 32);
}

inline uint32_t reverse_bits(uint32_t x) {
  x = __builtin_bswap32(x);  // bytes in one instruction, then bits within bytes
  x = ((x & 0x0f0f0f0fu) << 4) | ((x >> 4) & 0x0f0f0f0fu);
  x = ((x & 0x33333333u) << 2) | ((x >> 2) & 0x33333333u);
  x = ((x & 0x55555555u) << 1) | ((x >> 1) & 0x55555555u);
  return x;
}

/// The 24-bit floats of bit-reversed words: unit_float(reverse_bits(a)), and for two words
/// {unit_float(reverse_bits(a)), unit_float(reverse_bits(b))}. The last step of every request.
#if defined(__SSSE3__)
// With SSSE3 (every x86-64-v2 CPU) the words are reversed in a vector register, where the
// result is needed anyway for the conversion to float: one pshufb reverses the bytes of each
// 32-bit lane, and two more, used as 16-entry tables indexed by each byte's low and high
// nibble, put the reversed low nibble in the high half of the byte and vice versa. That is
// about half the instructions of the shift-and-mask reversal.
inline __m128i reverse_bits(__m128i v) {
  const __m128i byte_order = _mm_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
  const __m128i nibble = _mm_set1_epi8(0x0f);
  // Entry n is n with its four bits reversed, placed in the high / the low nibble (the high
  // table's entries from 0x80 up are written as the negative chars they are).
  const __m128i high_of = _mm_setr_epi8(0x00, -0x80, 0x40, -0x40, 0x20, -0x60, 0x60, -0x20, 0x10,
                                        -0x70, 0x50, -0x30, 0x30, -0x50, 0x70, -0x10);
  const __m128i low_of =
      _mm_setr_epi8(0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf);
  v = _mm_shuffle_epi8(v, byte_order);
  const __m128i low = _mm_and_si128(v, nibble), high = _mm_and_si128(_mm_srli_epi16(v, 4), nibble);
  return _mm_or_si128(_mm_shuffle_epi8(high_of, low), _mm_shuffle_epi8(low_of, high));
}
inline __m128 unit_floats_reversed(__m128i v) {
  // unit_float: the top 24 bits, exact in float, times 2^-24.
  return _mm_mul_ps(_mm_cvtepi32_ps(_mm_srli_epi32(reverse_bits(v), 8)), _mm_set1_ps(0x1p-24f));
}
inline float unit_float_reversed(uint32_t a) {
  return _mm_cvtss_f32(unit_floats_reversed(_mm_cvtsi32_si128(static_cast<int>(a))));
}
inline Vec2 unit_floats_reversed(uint32_t a, uint32_t b) {
  const __m128 f = unit_floats_reversed(
      _mm_cvtsi64_si128(static_cast<int64_t>(static_cast<uint64_t>(b) << 32 | a)));
  alignas(16) float out[4];
  _mm_store_ps(out, f);
  return {out[0], out[1]};
}
#else
inline float unit_float_reversed(uint32_t a) { return unit_float(reverse_bits(a)); }
// One 64-bit reversal does both words: it reverses each half and swaps the halves.
inline Vec2 unit_floats_reversed(uint32_t a, uint32_t b) {
  uint64_t x = static_cast<uint64_t>(a) << 32 | b;
  x = __builtin_bswap64(x);
  x = ((x & 0x0f0f0f0f0f0f0f0fULL) << 4) | ((x >> 4) & 0x0f0f0f0f0f0f0f0fULL);
  x = ((x & 0x3333333333333333ULL) << 2) | ((x >> 2) & 0x3333333333333333ULL);
  x = ((x & 0x5555555555555555ULL) << 1) | ((x >> 1) & 0x5555555555555555ULL);
  return {unit_float(static_cast<uint32_t>(x)), unit_float(static_cast<uint32_t>(x >> 32))};
}
#endif

/// Four words at once (a GCC vector: one SSE register on x86-64). The Sobol sampler's batch
/// requests hash four samples of a pixel together, with the very operations of one word.
using U32x4 = uint32_t __attribute__((vector_size(16)));

inline U32x4 reverse_bits(U32x4 v) {
#if defined(__SSSE3__)
  return reinterpret_cast<U32x4>(reverse_bits(reinterpret_cast<__m128i>(v)));
#else
  return U32x4{reverse_bits(v[0]), reverse_bits(v[1]), reverse_bits(v[2]), reverse_bits(v[3])};
#endif
}

/// unit_float(reverse_bits(v[l])) for each lane l.
inline std::array<float, 4> unit_floats_reversed(U32x4 v) {
#if defined(__SSSE3__)
  alignas(16) std::array<float, 4> out;
  _mm_store_ps(out.data(), unit_floats_reversed(reinterpret_cast<__m128i>(v)));
  return out;
#else
  return {unit_float_reversed(v[0]), unit_float_reversed(v[1]), unit_float_reversed(v[2]),
          unit_float_reversed(v[3])};
#endif
}

/// The requests of one bounce as Sampler::batch_bounce makes them: the dimension's offset in
/// the bounce, 1D or 2D, and the group of BounceNumbers it fills.
struct BounceRequest {
  uint32_t offset;
  bool two_d;
  uint32_t group;
};
constexpr std::array<BounceRequest, 5> kBounceRequests = {{
    {dims::kLightChoice, false, BounceNumbers::kLightChoice},
    {dims::kLightPoint, true, BounceNumbers::kLight},
    {dims::kBsdfLobe, false, BounceNumbers::kLobe},
    {dims::kBsdfDir, true, BounceNumbers::kDir},
    {dims::kRoulette, false, BounceNumbers::kRoulette},
}};

/// Stores request r's numbers (y: 2D requests only) in n.
inline void store(BounceNumbers& n, size_t r, float x, float y) {
  switch (r) {
    case 0:
      n.light_choice = x;
      break;
    case 1:
      n.light_point = {x, y};
      break;
    case 2:
      n.lobe = x;
      break;
    case 3:
      n.dir = {x, y};
      break;
    default:
      n.roulette = x;
      break;
  }
}

/// A bounce's batch one sample at a time: for sample i, start(ids[i]) and, for each request in
/// `want`, draw(dimension, two_d) (a Vec2; y ignored for 1D requests).
template <typename Start, typename Draw>
void batch_by_request(std::span<const SampleId> ids, uint32_t bounce_dim,
                      std::span<BounceNumbers> out, uint32_t want, Start start, Draw draw) {
  for (size_t i = 0; i < ids.size(); ++i) {
    start(ids[i]);
    out[i] = BounceNumbers();
    for (size_t r = 0; r < kBounceRequests.size(); ++r) {
      const BounceRequest& q = kBounceRequests[r];
      if (!(want & q.group)) continue;
      const Vec2 v = draw(bounce_dim + q.offset, q.two_d);
      store(out[i], r, v.x, q.two_d ? v.y : 0);
    }
  }
}

/// The key of an owen_hash: the addend and odd multiplier of each of its two rounds, all four
/// taken from one 64-bit key (the first round's are its halves, the second round's the halves
/// of its product with the golden ratio), once per key rather than once per hash.
struct OwenKey {
  uint32_t add0 = 0, mul0 = 1, add1 = 0, mul1 = 1;
};
inline OwenKey owen_key(uint64_t key) {
  const uint64_t key2 = key * 0x9e3779b97f4a7c15ULL;
  return {static_cast<uint32_t>(key), static_cast<uint32_t>(key >> 32) | 1u,
          static_cast<uint32_t>(key2 >> 32), static_cast<uint32_t>(key2) | 1u};
}

/// A keyed bijection of 32-bit words in which bit k of the result is bit k of the input
/// XOR a pseudo-random function of the input's bits below k (Laine & Karras 2011). Read in
/// bit-reversed order (bit 31 = first binary digit) this is a nested (Owen) scramble: one
/// pseudo-random flip per node of the binary digit tree. Only additions, odd multiplications
/// and x ^= x * even are used, since those move information from low bits to high bits only
/// (bit k of x * c depends on bits <= k of x, and with c even on bits < k), and each is a
/// bijection that keeps bit k's own value in the XOR.
///
/// Two rounds with independent key words. One round in Vegdahl's order (x ^= x * c; add; odd
/// multiply; x ^= x * c') was tried: for some keys the scrambles of two dimensions come out
/// related, and a whole photon map, which draws every photon under one key per dimension, then
/// carries a bias that no photon count removes (the a = 0.5 furnace stayed 1.9 % high from 2k
/// to 512k photons at one seed; Sampler.OnePixelsDimensionsStayUncorrelatedOverManyIndices
/// fails for it). Two rounds leave estimator variances about 5 % above a true nested uniform
/// scramble's at 16 points (docs/sampling.md).
///
/// A template so that it runs on one word or on a vector of words (U32x4) alike.
template <typename U>
inline U owen_hash(U x, OwenKey key) {
  x += key.add0;
  x ^= x * 0x6c8e9cf4u;
  x *= key.mul0;
  x ^= x * 0xa2d1b96cu;
  x += key.add1;
  x ^= x * 0x3b4f3f52u;
  x *= key.mul1;
  x ^= x * 0x1d9a7e34u;
  return x;
}

/// Owen scramble of a base-2 fraction stored in the top bits of `x` (bit 31 = 1/2): each digit
/// is flipped according to the digits before it.
inline uint32_t nested_scramble(uint32_t x, OwenKey key) {
  return reverse_bits(owen_hash(reverse_bits(x), key));
}

/// A keyed pseudo-random permutation of [0, n): "swap-or-not" rounds (Hoang, Morris & Rogaway
/// 2012), each an involution of [0, n) pairing i with pivot - i, so no cycle walking is needed,
/// followed by a random rotation that makes every element's image exactly uniform over keys
/// (and the images of one element under two keys independent).
inline uint32_t permute(uint32_t i, uint32_t n, uint64_t key) {
  if (n <= 1) return 0;
  constexpr int kRounds = 6;
  uint64_t k = key;
  for (int r = 0; r < kRounds; ++r) {
    k = k * kLcgMul + kLcgAdd;
    const uint32_t pivot = scale_to(static_cast<uint32_t>(k >> 32), n);
    const uint32_t partner = pivot >= i ? pivot - i : pivot + n - i;
    const uint64_t y = std::max(i, partner);  // the pair's shared name decides the swap
    const uint64_t coin = ((y * 0x9e3779b97f4a7c15ULL) ^ k) * 0xd1342543de82ef95ULL;
    i = (coin >> 63) ? partner : i;
  }
  const uint32_t rotated = i + scale_to(static_cast<uint32_t>(key), n);
  return rotated >= n ? rotated - n : rotated;
}

/// (s + jitter) / n as a float, nudged by one ulp where rounding to float would carry it
/// across a stratum boundary, so that floor(v * n) == s holds exactly (and so v < 1). Exact
/// for n <= 2^24, where v * n is exact in double and a stratum is at least one float wide.
inline float in_stratum(uint32_t s, float jitter, uint32_t n) {
  float v = static_cast<float>((s + static_cast<double>(jitter)) / n);
  if (static_cast<double>(v) * n >= s + 1.0) {
    v = std::nextafter(v, 0.0f);
  } else if (static_cast<double>(v) * n < s) {
    v = std::nextafter(v, 1.0f);
  }
  return v;
}

/// A key for item `i` below an already random `key` (one mix64; cheaper than hash_combine).
inline uint64_t derive(uint64_t key, uint64_t i) {
  return mix64(key + (i + 1) * 0x9e3779b97f4a7c15ULL);
}

inline uint64_t pixel_key(uint64_t seed, uint32_t px, uint32_t py) {
  return hash_combine(seed, (static_cast<uint64_t>(px) << 32) | py);
}

// ---------------------------------------------------------------------------------------
// Radical inverses
// ---------------------------------------------------------------------------------------

constexpr int kPrimeCount = 256;

constexpr std::array<uint32_t, kPrimeCount> first_primes() {
  std::array<uint32_t, kPrimeCount> primes{};
  int count = 0;
  for (uint32_t n = 2; count < kPrimeCount; ++n) {
    bool prime = true;
    for (int i = 0; i < count && primes[i] * primes[i] <= n; ++i) {
      if (n % primes[i] == 0) {
        prime = false;
        break;
      }
    }
    if (prime) primes[count++] = n;
  }
  return primes;
}
constexpr std::array<uint32_t, kPrimeCount> kPrimes = first_primes();
static_assert(kPrimes[0] == 2 && kPrimes[1] == 3 && kPrimes[255] == 1619);

/// Random affine permutation a -> m a + r (mod p) of the digits of a prime base p, keyed by
/// one node of the digit tree. AGL(1, p) is sharply 2-transitive: two distinct digits map to a
/// uniformly random pair of distinct digits, which is all the variance of an Owen-scrambled
/// estimator depends on, so this costs one multiply where a uniform permutation costs a loop.
inline uint32_t affine_digit(uint32_t digit, uint32_t p, uint64_t node) {
  const uint32_t m = 1 + scale_to(static_cast<uint32_t>(node >> 32), p - 1);
  const uint32_t r = scale_to(static_cast<uint32_t>(node), p);
  return (m * digit + r) % p;
}

/// The digit loop of owen_radical_inverse; `Index` is uint32_t where the index fits, as 32-bit
/// division is several times faster than 64-bit division.
template <typename Index>
float scrambled_digits(Index index, uint32_t p, uint64_t key) {
  uint64_t node = key;
  uint32_t digits = 0, scale = 1;  // the scrambled digits so far as an integer, and p^count
  do {
    const Index rest = index / p;
    const uint32_t digit = static_cast<uint32_t>(index - rest * p);
    digits = digits * p + affine_digit(digit, p, node);
    scale *= p;
    node = mix64(node + digit + 1);
    index = rest;
  } while (static_cast<uint64_t>(scale) * p <= (1u << 24));
  // Digits below 1 / scale are finer than float resolution: one uniform tail stands in for
  // them, hashed with the index digits not yet used so that no two indices coincide. The
  // result stays inside the digits' interval, so every stratification is kept exactly.
  return in_stratum(digits, unit_float(derive(node, index)), scale);
}

/// Owen-scrambled radical inverse of `index` in prime base `p`: digit k of the result is
/// digit k of the index permuted by a permutation chosen by hashing `key` with digits 0..k-1
/// (the node of the digit tree), for every digit of weight >= 2^-24; digits past the index's
/// last non-zero one are scrambled zeros, i.e. random, as in Owen's infinite-digit scrambling.
/// Base 2 uses the bitwise hash on the index's low 32 bits (24 reach a float), rekeyed by the
/// high bits so that indices 2^32 apart do not coincide.
float owen_radical_inverse(uint64_t index, uint32_t p, uint64_t key) {
  if (p == 2) {
    const uint64_t block_key = index >> 32 ? derive(key, index >> 32) : key;
    return unit_float(reverse_bits(owen_hash(static_cast<uint32_t>(index), owen_key(block_key))));
  }
  if (index <= UINT32_MAX) return scrambled_digits(static_cast<uint32_t>(index), p, key);
  return scrambled_digits(index, p, key);
}

// ---------------------------------------------------------------------------------------
// Samplers
// ---------------------------------------------------------------------------------------

/// Counter-based: dimension d of a sample is a hash of (sample key, d), i.e. output d + 1 of
/// the SplitMix64 generator (derive is its step and finaliser) seeded with the sample's key.
/// So values are pure functions of (seed, pixel, index, dimension), seek is free, and the
/// draws of one request do not wait on one another. The pixel key (two mixes) is kept while
/// start is called for the same pixel, as the render driver does for all of a pixel's samples.
class IndependentSampler final : public Sampler {
 public:
  explicit IndependentSampler(uint64_t seed) : seed_(seed) {}
  void start(uint32_t px, uint32_t py, uint64_t index) override {
    if (!pixel_valid_ || px != px_ || py != py_) {
      pixel_key_ = pixel_key(seed_, px, py);
      px_ = px;
      py_ = py;
      pixel_valid_ = true;
    }
    sample_key_ = derive(pixel_key_, index);
    dim_ = 0;
  }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override { return unit_float(derive(sample_key_, dim_++)); }
  Vec2 next_2d() override {
    const float x = unit_float(derive(sample_key_, dim_));
    const float y = unit_float(derive(sample_key_, dim_ + 1));
    dim_ += 2;
    return {x, y};
  }
  /// Each number is one hash of (sample key, dimension), so a batch is a plain loop over
  /// the requests (no virtual call per request).
  void batch_bounce(std::span<const SampleId> ids, uint32_t bounce_dim,
                    std::span<BounceNumbers> out, uint32_t want) override {
    batch_by_request(
        ids, bounce_dim, out, want, [this](const SampleId& id) { start(id.x, id.y, id.index); },
        [this](uint32_t d, bool two_d) {
          return Vec2{unit_float(derive(sample_key_, d)),
                      two_d ? unit_float(derive(sample_key_, d + 1)) : 0.0f};
        });
  }
  std::unique_ptr<Sampler> clone() const override {
    return std::make_unique<IndependentSampler>(*this);
  }

 private:
  uint64_t seed_;
  uint64_t pixel_key_ = 0, sample_key_ = 0;
  uint32_t px_ = 0, py_ = 0, dim_ = 0;
  bool pixel_valid_ = false;
};

/// Jittered strata over the spp samples of a round: 1D requests use spp strata, 2D requests a
/// multi-jittered grid (Chiu, Shirley & Wang 1994) of nx x ny = spp cells that is also
/// stratified into spp strata along each axis. Sample j of the round gets stratum/cell
/// permute(j) with a permutation keyed by (pixel, dimension, round).
class StratifiedSampler final : public Sampler {
 public:
  StratifiedSampler(uint64_t seed, uint32_t spp) : seed_(seed), spp_(spp) {
    // The most square factorisation spp = nx * ny (nx <= ny); a prime spp gives nx = 1, a
    // Latin hypercube.
    nx_ = 1;
    for (uint32_t f = 1; static_cast<uint64_t>(f) * f <= spp; ++f) {
      if (spp % f == 0) nx_ = f;
    }
    ny_ = spp / nx_;
  }
  void start(uint32_t px, uint32_t py, uint64_t index) override {
    const uint64_t pixel = pixel_key(seed_, px, py);
    round_key_ = derive(pixel ^ kSaltRound, index / spp_);
    sample_key_ = derive(pixel, index);
    j_ = static_cast<uint32_t>(index % spp_);
    dim_ = 0;
  }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override {
    const uint32_t d = dim_++;
    const uint32_t s = permute(j_, spp_, derive(round_key_, d));
    return in_stratum(s, unit_float(derive(sample_key_, d)), spp_);
  }
  Vec2 next_2d() override {
    const uint32_t d = dim_;
    dim_ += 2;
    const uint64_t key = derive(round_key_, d | kSalt2d);
    const uint32_t cell = permute(j_, spp_, key);
    const uint32_t cx = cell % nx_, cy = cell / nx_;
    // Within column cx the ny samples take distinct x sub-strata, within row cy the nx
    // samples distinct y sub-strata: spp fine strata per axis, one sample each.
    const uint32_t sx = permute(cy, ny_, derive(key ^ kSaltX, cx));
    const uint32_t sy = permute(cx, nx_, derive(key ^ kSaltY, cy));
    const uint64_t jitter = derive(sample_key_, d | kSalt2d);
    return {in_stratum(cx * ny_ + sx, unit_float(jitter), spp_),
            in_stratum(cy * nx_ + sy, unit_float(static_cast<uint32_t>(jitter)), spp_)};
  }
  std::unique_ptr<Sampler> clone() const override {
    return std::make_unique<StratifiedSampler>(*this);
  }

 private:
  uint64_t seed_;
  uint32_t spp_, nx_, ny_;
  uint64_t round_key_ = 0, sample_key_ = 0;
  uint32_t j_ = 0, dim_ = 0;
};

/// Halton: dimension d is the radical inverse in base kPrimes[d], Owen-scrambled per
/// (pixel, dimension); past the table, independent hashed values.
class HaltonSampler final : public Sampler {
 public:
  explicit HaltonSampler(uint64_t seed) : seed_(seed) {}
  void start(uint32_t px, uint32_t py, uint64_t index) override {
    pixel_key_ = pixel_key(seed_, px, py);
    index_ = index;
    dim_ = 0;
  }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override { return value(dim_++); }
  Vec2 next_2d() override {
    const float x = value(dim_);
    const float y = value(dim_ + 1);
    dim_ += 2;
    return {x, y};
  }
  std::unique_ptr<Sampler> clone() const override { return std::make_unique<HaltonSampler>(*this); }

 private:
  float value(uint32_t d) const {
    if (d < kPrimeCount) return owen_radical_inverse(index_, kPrimes[d], derive(pixel_key_, d));
    return unit_float(derive(derive(pixel_key_, index_), d));
  }

  uint64_t seed_;
  uint64_t pixel_key_ = 0, index_ = 0;
  uint32_t dim_ = 0;
};

/// Hammersley: the spp points of a round are i = 0..spp-1 with dimension 0 = (i + jitter) / spp
/// and dimension d >= 1 the radical inverse of i in base kPrimes[d - 1], Owen-scrambled per
/// (pixel, round, dimension). The round's points are visited in an order permuted per
/// (pixel, round), so that sample j of neighbouring pixels is not the same point.
class HammersleySampler final : public Sampler {
 public:
  HammersleySampler(uint64_t seed, uint32_t spp) : seed_(seed), spp_(spp) {}
  void start(uint32_t px, uint32_t py, uint64_t index) override {
    const uint64_t pixel = pixel_key(seed_, px, py);
    round_key_ = derive(pixel ^ kSaltRound, index / spp_);
    sample_key_ = derive(pixel, index);
    point_ = permute(static_cast<uint32_t>(index % spp_), spp_, round_key_ ^ kSaltOrder);
    dim_ = 0;
  }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override { return value(dim_++); }
  Vec2 next_2d() override {
    const float x = value(dim_);
    const float y = value(dim_ + 1);
    dim_ += 2;
    return {x, y};
  }
  std::unique_ptr<Sampler> clone() const override {
    return std::make_unique<HammersleySampler>(*this);
  }

 private:
  float value(uint32_t d) const {
    if (d == 0) return in_stratum(point_, unit_float(derive(sample_key_, 0)), spp_);
    if (d <= kPrimeCount) {
      return owen_radical_inverse(point_, kPrimes[d - 1], derive(round_key_, d));
    }
    return unit_float(derive(sample_key_, d));
  }

  uint64_t seed_;
  uint32_t spp_;
  uint64_t round_key_ = 0, sample_key_ = 0;
  uint32_t point_ = 0, dim_ = 0;
};

/// Bit-reversed Sobol dimension 1: bit k of the result is the XOR of the index bits j whose
/// position j contains k as a bit subset (Lucas: C(j, k) is odd), since the generator matrix of
/// that dimension is Pascal's triangle mod 2. Five steps of a subset-sum transform.
template <typename U>
inline U sobol1_reversed(U i) {
  i ^= (i >> 1) & 0x55555555u;
  i ^= (i >> 2) & 0x33333333u;
  i ^= (i >> 4) & 0x0f0f0f0fu;
  i ^= (i >> 8) & 0x00ff00ffu;
  i ^= (i >> 16) & 0x0000ffffu;
  return i;
}

/// Owen-scrambled Sobol after Burley 2020. Every 2D request takes Sobol dimensions 0 and 1
/// (van der Corput and Pascal), a (0,2)-sequence, at an index shuffled by an Owen scramble of
/// the index's bits (which maps each aligned block of 2^m indices onto an aligned block) and
/// scrambles each coordinate, all keyed by (pixel, dimension): the first 2^m samples of every
/// pair are a (0,m,2)-net. 1D requests use van der Corput with their own shuffle and scramble.
/// Indices past 2^32 start a new, independently scrambled sequence.
///
/// The keys of a request depend on (seed, pixel, index >> 32, dimension, 1D or 2D) but not on
/// the index itself, and the render driver starts all of a pixel's samples in a row: the keys
/// of the first kCachedDims dimensions are memoised, filled on first use and forgotten when
/// start moves to another pixel or block of 2^32 indices. The memo holds only values that are
/// pure functions of the block key, so it changes no output; a clone copies it with the rest.
class SobolSampler final : public Sampler {
 public:
  explicit SobolSampler(uint64_t seed) : seed_(seed) {}
  void start(uint32_t px, uint32_t py, uint64_t index) override {
    const uint64_t block = index >> 32;
    if (stamp_ == 0 || px != px_ || py != py_ || block != block_) {
      block_key_ = hash_combine(pixel_key(seed_, px, py), block);
      px_ = px;
      py_ = py;
      block_ = block;
      forget_keys();
    }
    index_reversed_ = reverse_bits(static_cast<uint32_t>(index));
    dim_ = 0;
  }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override {
    const Keys& k = keys(dim_++, false);
    return unit_float_reversed(owen_hash(shuffled_index(k.shuffle), k.x));
  }
  Vec2 next_2d() override {
    const Keys& k = keys(dim_, true);
    dim_ += 2;
    const uint32_t i = shuffled_index(k.shuffle);
    // nested_scramble(van der Corput(i)) = reverse(owen_hash(i)), and likewise for dim 1; both
    // reversals are done at once.
    return unit_floats_reversed(owen_hash(i, k.x), owen_hash(sobol1_reversed(i), k.y));
  }
  void batch_bounce(std::span<const SampleId> ids, uint32_t bounce_dim,
                    std::span<BounceNumbers> out, uint32_t want) override {
    for (size_t first = 0; first < ids.size();) {
      const SampleId& a = ids[first];
      size_t end = first + 1;
      while (end < ids.size() && ids[end].x == a.x && ids[end].y == a.y &&
             ids[end].index >> 32 == a.index >> 32)
        ++end;
      start(a.x, a.y, a.index);
      RequestKeys k;  // copies: requests past kCachedDims share one entry
      for (size_t r = 0; r < kBounceRequests.size(); ++r)
        if (want & kBounceRequests[r].group)
          k[r] = keys(bounce_dim + kBounceRequests[r].offset, kBounceRequests[r].two_d);
      for (size_t i = first; i < end; i += 4) {
        const size_t lanes = std::min<size_t>(4, end - i);
        bounce4(ids.subspan(i, lanes), k, want, out.subspan(i, lanes));
      }
      first = end;
    }
  }
  std::unique_ptr<Sampler> clone() const override { return std::make_unique<SobolSampler>(*this); }

 private:
  struct Keys;
  using RequestKeys = std::array<Keys, kBounceRequests.size()>;

  /// The bounce's requests in `want` for up to four samples of the current pixel (keys k),
  /// with the arithmetic of next_1d / next_2d word by word. The requests' hash chains are
  /// independent and advanced side by side: one chain alone is a series of dependent
  /// multiplies, so that is where the time goes. (An AVX2 version with eight samples per
  /// register measured no faster: the chains' latency is the cost.)
  void bounce4(std::span<const SampleId> ids, const RequestKeys& k, uint32_t want,
               std::span<BounceNumbers> out) {
    constexpr size_t kRequests = kBounceRequests.size();
    U32x4 index_reversed{};
    for (size_t l = 0; l < ids.size(); ++l)
      index_reversed[l] = reverse_bits(static_cast<uint32_t>(ids[l].index));
    auto wanted = [want](size_t r) { return (want & kBounceRequests[r].group) != 0; };
    std::array<U32x4, kRequests> shuffled{}, x{}, y{};
    for (size_t r = 0; r < kRequests; ++r)
      if (wanted(r)) shuffled[r] = reverse_bits(owen_hash(index_reversed, k[r].shuffle));
    for (size_t r = 0; r < kRequests; ++r) {
      if (!wanted(r)) continue;
      x[r] = owen_hash(shuffled[r], k[r].x);
      if (kBounceRequests[r].two_d) y[r] = owen_hash(sobol1_reversed(shuffled[r]), k[r].y);
    }
    std::array<std::array<float, 4>, kRequests> fx{}, fy{};
    for (size_t r = 0; r < kRequests; ++r) {
      if (!wanted(r)) continue;
      fx[r] = unit_floats_reversed(x[r]);
      if (kBounceRequests[r].two_d) fy[r] = unit_floats_reversed(y[r]);
    }
    for (size_t l = 0; l < out.size(); ++l) {
      BounceNumbers& n = out[l];
      n = BounceNumbers();
      for (size_t r = 0; r < kRequests; ++r)
        if (wanted(r)) store(n, r, fx[r][l], fy[r][l]);
    }
  }

  /// Memoised dimensions: 16 bounces' worth but for bounce 15's last two (dims::bounce(16)
  /// is 130); deeper requests derive their keys each time.
  static constexpr uint32_t kCachedDims = 128;

  /// The index shuffle's key and the scramble keys of a request's coordinates (y: 2D only);
  /// the entry is valid while `stamp` equals the sampler's stamp_.
  struct Keys {
    OwenKey shuffle, x, y;
    uint32_t stamp;
    uint32_t unused[3];  // 64 bytes: one cache line, and an entry's address is a shift away
  };

  /// A 1D and a 2D request at one dimension have different keys, so different entries: a
  /// dimension d below kCachedDims has entry 2d for 1D and 2d + 1 for 2D.
  const Keys& keys(uint32_t d, bool two_d) {
    if (d < kCachedDims) {
      const Keys& k = cache_[2 * d + (two_d ? 1 : 0)];
      if (k.stamp == stamp_) return k;
    }
    return fill(d, two_d);
  }

  /// The keys as hashes of the block key (kept out of line: the render driver misses once per
  /// pixel and dimension).
  [[gnu::noinline]] const Keys& fill(uint32_t d, bool two_d) {
    const uint64_t key = derive(block_key_, two_d ? d | kSalt2d : d);
    Keys& k = d < kCachedDims ? cache_[2 * d + (two_d ? 1 : 0)] : uncached_;
    k = {owen_key(key),
         owen_key(mix64(key ^ kSaltX)),
         two_d ? owen_key(mix64(key ^ kSaltY)) : OwenKey{},
         stamp_,
         {}};
    return k;
  }

  /// Invalidates every entry by moving to a stamp no entry holds (0 never is, after a start).
  void forget_keys() {
    if (++stamp_ == 0) {
      for (Keys& k : cache_) k.stamp = 0;
      stamp_ = 1;
    }
  }

  /// nested_scramble(index, key), with the index's bit reversal done once per sample (in
  /// start). Its result goes on to integer multiplies, so its reversal stays scalar
  /// (through SSE and back measured slower).
  uint32_t shuffled_index(OwenKey key) const {
    return reverse_bits(owen_hash(index_reversed_, key));
  }

  uint64_t seed_;
  uint64_t block_key_ = 0, block_ = 0;
  uint32_t px_ = 0, py_ = 0;
  uint32_t index_reversed_ = 0, dim_ = 0;
  uint32_t stamp_ = 0;  // 0 until the first start
  std::array<Keys, 2 * kCachedDims> cache_{};
  Keys uncached_{};
};

constexpr std::array<std::pair<SamplerKind, std::string_view>, 5> kKindNames = {{
    {SamplerKind::Independent, "independent"},
    {SamplerKind::Stratified, "stratified"},
    {SamplerKind::Halton, "halton"},
    {SamplerKind::Hammersley, "hammersley"},
    {SamplerKind::Sobol, "sobol"},
}};

}  // namespace

void Sampler::batch_bounce(std::span<const SampleId> ids, uint32_t bounce_dim,
                           std::span<BounceNumbers> out, uint32_t want) {
  batch_by_request(
      ids, bounce_dim, out, want, [this](const SampleId& id) { start(id.x, id.y, id.index); },
      [this](uint32_t d, bool two_d) {
        seek(d);
        return two_d ? next_2d() : Vec2{next_1d(), 0.0f};
      });
}

SamplerKind parse_sampler_kind(std::string_view name) {
  for (const auto& [kind, kind_name] : kKindNames) {
    if (name == kind_name) return kind;
  }
  std::string valid;
  for (const auto& entry : kKindNames) {
    if (!valid.empty()) valid += ", ";
    valid += entry.second;
  }
  throw std::invalid_argument("unknown sampler '" + std::string(name) + "' (valid: " + valid + ")");
}

std::string_view sampler_kind_name(SamplerKind kind) {
  for (const auto& [k, name] : kKindNames) {
    if (k == kind) return name;
  }
  throw std::invalid_argument("invalid SamplerKind " + std::to_string(static_cast<int>(kind)));
}

std::unique_ptr<Sampler> make_sampler(SamplerKind kind, uint64_t seed, uint32_t spp) {
  if (spp == 0) throw std::invalid_argument("make_sampler: spp must be at least 1");
  switch (kind) {
    case SamplerKind::Independent:
      return std::make_unique<IndependentSampler>(seed);
    case SamplerKind::Stratified:
      return std::make_unique<StratifiedSampler>(seed, spp);
    case SamplerKind::Halton:
      return std::make_unique<HaltonSampler>(seed);
    case SamplerKind::Hammersley:
      return std::make_unique<HammersleySampler>(seed, spp);
    case SamplerKind::Sobol:
      return std::make_unique<SobolSampler>(seed);
  }
  throw std::invalid_argument("make_sampler: invalid SamplerKind " +
                              std::to_string(static_cast<int>(kind)));
}

}  // namespace caustic
