// Tests of core/sampler.h. Every input is fixed (seeds, pixels, indices), so each outcome is
// deterministic; the statistical tests state their significance level, Sidak-corrected over
// the comparisons they make, and each is built so that a broken sampler fails it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "core/rng.h"
#include "core/sampler.h"
#include "stats.h"

namespace caustic {
namespace {

constexpr SamplerKind kKinds[] = {SamplerKind::Independent, SamplerKind::Stratified,
                                  SamplerKind::Halton, SamplerKind::Hammersley, SamplerKind::Sobol};
constexpr int kKindCount = 5;

std::string name(SamplerKind kind) { return std::string(sampler_kind_name(kind)); }

/// The dimensions of one path of `bounces` bounces, requested 1D or 2D as docs/sampling.md
/// allocates them, each request after a seek to its own dimension; entry d is dimension d.
std::vector<float> draw_path(Sampler& s, uint32_t px, uint32_t py, uint64_t index,
                             uint32_t bounces) {
  std::vector<float> v(dims::bounce(bounces));
  auto put_1d = [&](uint32_t d) {
    s.seek(d);
    v[d] = s.next_1d();
  };
  auto put_2d = [&](uint32_t d) {
    s.seek(d);
    const Vec2 p = s.next_2d();
    v[d] = p.x;
    v[d + 1] = p.y;
  };
  s.start(px, py, index);
  put_2d(dims::kPixel);
  for (uint32_t k = 0; k < bounces; ++k) {
    const uint32_t b = dims::bounce(k);
    put_1d(b + dims::kLightChoice);
    put_2d(b + dims::kLightPoint);
    put_1d(b + dims::kBsdfLobe);
    put_2d(b + dims::kBsdfDir);
    put_1d(b + dims::kRoulette);
    put_1d(b + dims::kSpare);
  }
  return v;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

/// The 2D points of requests at dimension `dim` for samples first..first+n-1 of one pixel.
std::vector<Vec2> points_2d(Sampler& s, uint32_t px, uint32_t py, uint64_t first, uint32_t n,
                            uint32_t dim) {
  std::vector<Vec2> pts(n);
  for (uint32_t i = 0; i < n; ++i) {
    s.start(px, py, first + i);
    s.seek(dim);
    pts[i] = s.next_2d();
  }
  return pts;
}

std::vector<float> points_1d(Sampler& s, uint32_t px, uint32_t py, uint64_t first, uint32_t n,
                             uint32_t dim) {
  std::vector<float> pts(n);
  for (uint32_t i = 0; i < n; ++i) {
    s.start(px, py, first + i);
    s.seek(dim);
    pts[i] = s.next_1d();
  }
  return pts;
}

/// True when each of the n intervals [k/n, (k+1)/n) holds exactly one of the n values.
bool one_per_stratum(const std::vector<float>& v, uint32_t n) {
  if (v.size() != n) return false;
  std::vector<int> count(n, 0);
  for (float x : v) {
    const double cell = std::floor(static_cast<double>(x) * n);
    if (cell < 0 || cell >= n || count[static_cast<size_t>(cell)]++ > 0) return false;
  }
  return true;
}

/// True when each cell of an nx x ny grid over [0,1)^2 holds exactly one point (nx * ny points).
bool one_per_cell(const std::vector<Vec2>& pts, uint32_t nx, uint32_t ny) {
  if (pts.size() != static_cast<size_t>(nx) * ny) return false;
  std::vector<int> count(pts.size(), 0);
  for (Vec2 p : pts) {
    const double cx = std::floor(static_cast<double>(p.x) * nx);
    const double cy = std::floor(static_cast<double>(p.y) * ny);
    if (cx < 0 || cx >= nx || cy < 0 || cy >= ny) return false;
    if (count[static_cast<size_t>(cy) * nx + static_cast<size_t>(cx)]++ > 0) return false;
  }
  return true;
}

/// (0,m,2)-net in base 2: every elementary interval of area 2^-m (2^k x 2^(m-k) grids,
/// k = 0..m) holds exactly one of the 2^m points.
bool is_02_net(const std::vector<Vec2>& pts, int m) {
  for (int k = 0; k <= m; ++k) {
    if (!one_per_cell(pts, 1u << k, 1u << (m - k))) return false;
  }
  return true;
}

uint32_t nth_prime(int n) {  // nth_prime(0) == 2
  int count = -1;
  for (uint32_t p = 2;; ++p) {
    bool prime = true;
    for (uint32_t q = 2; q * q <= p; ++q) prime = prime && (p % q != 0);
    if (prime && ++count == n) return p;
  }
}

// ---------------------------------------------------------------------------------------

TEST(SamplerKind, ParseAndNameRoundTrip) {
  for (SamplerKind kind : kKinds) EXPECT_EQ(parse_sampler_kind(sampler_kind_name(kind)), kind);
  EXPECT_EQ(parse_sampler_kind("sobol"), SamplerKind::Sobol);
  EXPECT_EQ(sampler_kind_name(SamplerKind::Halton), "halton");
}

TEST(SamplerKind, UnknownNameThrowsListingValidNames) {
  for (const char* bad : {"", "Sobol", "random", "halton "}) {
    try {
      parse_sampler_kind(bad);
      ADD_FAILURE() << "no exception for '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      for (SamplerKind kind : kKinds) {
        EXPECT_NE(message.find(name(kind)), std::string::npos) << message;
      }
    }
  }
}

TEST(Sampler, ZeroSamplesPerPixelIsRejected) {
  for (SamplerKind kind : kKinds) EXPECT_THROW(make_sampler(kind, 1, 0), std::invalid_argument);
}

TEST(Sampler, ValuesLieInUnitInterval) {
  const uint32_t coords[] = {0, 1, 2, 1919, 65535, 0xffffffffu};
  const uint64_t big_indices[] = {(1ULL << 32) - 1, 1ULL << 32, (1ULL << 32) + 1, (1ULL << 40) + 7,
                                  ~0ULL};
  const uint32_t far_dims[] = {254, 255, 256, 257, 258, 1000, 1u << 20};
  for (SamplerKind kind : kKinds) {
    for (uint32_t spp : {1u, 3u, 7u, 16u}) {
      auto s = make_sampler(kind, 0x1234, spp);
      size_t bad = 0, total = 0;
      std::string first_bad;
      auto check = [&](float v, uint64_t index, uint32_t dim) {
        ++total;
        if (v >= 0.0f && v < 1.0f) return;
        if (bad++ == 0) {
          first_bad = std::to_string(v) + " at index " + std::to_string(index) + " dim " +
                      std::to_string(dim);
        }
      };
      std::vector<uint64_t> indices;
      for (uint64_t i = 0; i < 2 * spp + 3; ++i) indices.push_back(i);
      indices.insert(indices.end(), std::begin(big_indices), std::end(big_indices));
      for (uint32_t px : coords) {
        for (uint32_t py : {0u, 5u, 0xffffffffu}) {
          for (uint64_t index : indices) {
            const std::vector<float> path = draw_path(*s, px, py, index, 4);
            for (size_t d = 0; d < path.size(); ++d)
              check(path[d], index, static_cast<uint32_t>(d));
            for (uint32_t d : far_dims) {
              s->seek(d);
              check(s->next_1d(), index, d);
              s->seek(d);
              const Vec2 p = s->next_2d();
              check(p.x, index, d);
              check(p.y, index, d + 1);
            }
          }
        }
      }
      EXPECT_EQ(bad, 0u) << name(kind) << " spp " << spp << ": " << bad << " of " << total
                         << " values outside [0,1), first " << first_bad;
    }
  }
}

TEST(Sampler, DeterministicAndCloneGivesSameStream) {
  for (SamplerKind kind : kKinds) {
    SCOPED_TRACE(name(kind));
    auto a = make_sampler(kind, 99, 16);
    auto b = make_sampler(kind, 99, 16);
    for (uint64_t index : {0ULL, 1ULL, 15ULL, 16ULL, 37ULL, (1ULL << 33) + 3}) {
      const std::vector<float> first = draw_path(*a, 7, 11, index, 3);
      draw_path(*a, 8, 11, index + 1, 3);  // unrelated work in between
      EXPECT_TRUE(same_bits(first, draw_path(*a, 7, 11, index, 3))) << "index " << index;
      EXPECT_TRUE(same_bits(first, draw_path(*b, 7, 11, index, 3))) << "index " << index;
      auto c = a->clone();
      EXPECT_TRUE(same_bits(first, draw_path(*c, 7, 11, index, 3))) << "index " << index;
    }
  }
}

TEST(Sampler, SeekGivesTheSameValuesWhateverWasConsumedBefore) {
  for (SamplerKind kind : kKinds) {
    SCOPED_TRACE(name(kind));
    auto s = make_sampler(kind, 5, 8);
    for (uint64_t index = 0; index < 20; ++index) {
      const std::vector<float> path = draw_path(*s, 2, 3, index, 3);
      const uint32_t d = dims::bounce(2) + dims::kBsdfDir;
      s->start(2, 3, index);  // skip bounces 0 and 1 entirely
      s->seek(d);
      const Vec2 p = s->next_2d();
      EXPECT_EQ(p.x, path[d]);
      EXPECT_EQ(p.y, path[d + 1]);
      s->start(2, 3, index);  // consume a different number of dimensions first
      for (int i = 0; i < 5; ++i) s->next_1d();
      s->seek(d);
      const Vec2 q = s->next_2d();
      EXPECT_EQ(q.x, path[d]);
      EXPECT_EQ(q.y, path[d + 1]);
    }
  }
}

TEST(Sampler, QuasiRandomDimensionsDependOnlyOnTheirPosition) {
  // Apart from independent (whose stream restarts at each seek), drawing on without seeking
  // gives the same values as seeking to each request: a bounce consumes exactly kPerBounce
  // dimensions, so the sequential draws below land on the same dimensions as draw_path.
  static_assert(dims::kPerBounce == 8 && dims::bounce(0) == 2);
  for (SamplerKind kind : kKinds) {
    if (kind == SamplerKind::Independent) continue;
    SCOPED_TRACE(name(kind));
    auto s = make_sampler(kind, 5, 8);
    for (uint64_t index = 0; index < 20; ++index) {
      const std::vector<float> path = draw_path(*s, 4, 1, index, 2);
      std::vector<float> seq;
      auto put_2d = [&] {
        const Vec2 p = s->next_2d();
        seq.push_back(p.x);
        seq.push_back(p.y);
      };
      s->start(4, 1, index);
      put_2d();
      for (int k = 0; k < 2; ++k) {
        seq.push_back(s->next_1d());
        put_2d();
        seq.push_back(s->next_1d());
        put_2d();
        seq.push_back(s->next_1d());
        seq.push_back(s->next_1d());
      }
      EXPECT_TRUE(same_bits(seq, path)) << "index " << index;
      if (kind == SamplerKind::Halton || kind == SamplerKind::Hammersley) {
        // These two are pure functions of the dimension, whatever the request size.
        s->start(4, 1, index);
        s->seek(2);
        const Vec2 p = s->next_2d();
        EXPECT_EQ(p.x, path[2]);
        EXPECT_EQ(p.y, path[3]);
      }
    }
  }
}

TEST(Sampler, ValuesArePureFunctionsWhateverTheOrderOfRequests) {
  // Every request (pixel, index, dimension, 1D or 2D) is answered once by a fresh sampler, the
  // reference; then one sampler answers all of them pixel by pixel, consecutive indices in a
  // row (as the render driver asks), and again in a shuffled order that keeps moving between
  // pixels, between blocks of 2^32 indices and between 1D and 2D requests at one dimension, on
  // both sides of the dimensions the Sobol sampler memoises; a clone taken midway answers the
  // rest. Each answer must be bit-identical to the reference: what a sampler keeps between
  // requests (per-pixel keys) may save work but never change a value.
  struct Request {
    uint32_t px, py;
    uint64_t index;
    uint32_t dim;
    bool two_d;
  };
  std::vector<Request> requests;
  const uint64_t indices[] = {
      0, 1, 2, 5, 31, (1ULL << 32) - 1, 1ULL << 32, (1ULL << 32) + 5, 3ULL << 32 | 1};
  for (auto [px, py] : {std::pair{0u, 0u}, {1u, 0u}, {0u, 1u}, {77u, 3u}}) {
    for (uint64_t index : indices) {
      for (uint32_t dim : {0u, 1u, 2u, 7u, 10u, 126u, 127u, 128u, 129u, 255u, 256u, 300u}) {
        for (bool two_d : {false, true}) requests.push_back({px, py, index, dim, two_d});
      }
    }
  }
  auto answer = [](Sampler& s, const Request& r) {
    s.start(r.px, r.py, r.index);
    s.seek(r.dim);
    if (!r.two_d) return std::vector<float>{s.next_1d()};
    const Vec2 p = s.next_2d();
    return std::vector<float>{p.x, p.y};
  };
  for (SamplerKind kind : kKinds) {
    SCOPED_TRACE(name(kind));
    std::vector<std::vector<float>> reference;
    for (const Request& r : requests) reference.push_back(answer(*make_sampler(kind, 42, 8), r));
    auto s = make_sampler(kind, 42, 8);
    size_t mismatches = 0;
    for (size_t i = 0; i < requests.size(); ++i)
      mismatches += !same_bits(answer(*s, requests[i]), reference[i]);
    EXPECT_EQ(mismatches, 0u) << "in driver order";
    std::vector<size_t> order(requests.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    Pcg32 rng(7);
    for (size_t i = order.size() - 1; i > 0; --i)
      std::swap(order[i], order[rng.bounded(static_cast<uint32_t>(i + 1))]);
    mismatches = 0;
    std::unique_ptr<Sampler> clone;
    for (size_t i = 0; i < order.size(); ++i) {
      if (i == order.size() / 2) clone = s->clone();
      Sampler& t = clone ? *clone : *s;
      mismatches += !same_bits(answer(t, requests[order[i]]), reference[order[i]]);
    }
    EXPECT_EQ(mismatches, 0u) << "in shuffled order";
  }
}

TEST(Sampler, BatchBounceGivesWhatOneSampleAtATimeGives) {
  // batch_bounce on batches of 1 to 8 samples: runs of one pixel (as a packet of paths is),
  // pixels changing inside a batch, indices on both sides of 2^32, bounces on both sides of
  // the dimensions the Sobol sampler memoises, and several masks of wanted groups. Every
  // wanted number must be bit-identical to start, seek, next_1d / next_2d at its dimension;
  // the others 0.
  std::vector<SampleId> pool;
  for (uint64_t index :
       {0ULL, 1ULL, 2ULL, 3ULL, 4ULL, 5ULL, 6ULL, 7ULL, 8ULL, 13ULL, (1ULL << 32) - 1, 1ULL << 32})
    pool.push_back({5, 9, index});
  for (uint64_t index : {0ULL, 3ULL, 1ULL << 33}) pool.push_back({6, 9, index});
  pool.push_back({5, 9, 2});  // back to the first pixel
  auto bits = [](float v) {
    uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
  };
  for (SamplerKind kind : kKinds) {
    SCOPED_TRACE(name(kind));
    auto s = make_sampler(kind, 42, 8), reference = make_sampler(kind, 42, 8);
    size_t mismatches = 0, numbers = 0;
    using B = BounceNumbers;
    for (uint32_t want : {B::kAll, B::kLight | B::kDir, B::kDir | B::kRoulette, B::kLobe}) {
      for (uint32_t bounce : {0u, 1u, 15u, 16u, 40u}) {
        const uint32_t dim = dims::bounce(bounce);
        for (size_t first = 0; first < pool.size(); ++first)
          for (size_t n = 1; n <= 8 && first + n <= pool.size(); n += 3) {
            std::array<BounceNumbers, 8> out;
            out.fill({0.5f, {0.5f, 0.5f}, 0.5f, {0.5f, 0.5f}, 0.5f});  // must be overwritten
            s->batch_bounce(std::span(pool).subspan(first, n), dim, out, want);
            for (size_t i = 0; i < n; ++i) {
              const SampleId& id = pool[first + i];
              reference->start(id.x, id.y, id.index);
              reference->seek(dim + dims::kLightChoice);
              const float choice = reference->next_1d();
              const Vec2 point = reference->next_2d();
              reference->seek(dim + dims::kBsdfLobe);
              const float lobe = reference->next_1d();
              const Vec2 dir = reference->next_2d();
              reference->seek(dim + dims::kRoulette);
              const float roulette = reference->next_1d();
              const BounceNumbers& b = out[i];
              const float got[] = {b.light_choice, b.light_point.x, b.light_point.y, b.lobe,
                                   b.dir.x,        b.dir.y,         b.roulette};
              const float expected[] = {choice, point.x, point.y, lobe, dir.x, dir.y, roulette};
              const uint32_t group[] = {B::kLightChoice, B::kLight, B::kLight,   B::kLobe,
                                        B::kDir,         B::kDir,   B::kRoulette};
              for (int k = 0; k < 7; ++k) {
                mismatches += bits(got[k]) != bits(want & group[k] ? expected[k] : 0.0f);
                ++numbers;
              }
            }
          }
      }
    }
    EXPECT_EQ(mismatches, 0u) << "of " << numbers << " numbers";
  }
}

TEST(Sampler, DifferentSeedsAndPixelsGiveDifferentSequences) {
  // 16 samples x 18 dimensions; two independent uniform 24-bit values coincide with
  // probability 2^-24, so more than two coincidences out of 288 means the sequences are shared.
  auto sequence = [](SamplerKind kind, uint64_t seed, uint32_t px, uint32_t py) {
    auto s = make_sampler(kind, seed, 16);
    std::vector<float> all;
    for (uint64_t i = 0; i < 16; ++i) {
      const std::vector<float> path = draw_path(*s, px, py, i, 2);
      all.insert(all.end(), path.begin(), path.end());
    }
    return all;
  };
  auto coincidences = [](const std::vector<float>& a, const std::vector<float>& b) {
    int n = 0;
    for (size_t i = 0; i < a.size(); ++i) n += a[i] == b[i];
    return n;
  };
  for (SamplerKind kind : kKinds) {
    SCOPED_TRACE(name(kind));
    const std::vector<float> base = sequence(kind, 1, 10, 10);
    EXPECT_LE(coincidences(base, sequence(kind, 2, 10, 10)), 2) << "seed ignored";
    EXPECT_LE(coincidences(base, sequence(kind, 1ULL << 32 | 1, 10, 10)), 2) << "seed high bits";
    EXPECT_LE(coincidences(base, sequence(kind, 1, 11, 10)), 2) << "px ignored";
    EXPECT_LE(coincidences(base, sequence(kind, 1, 10, 11)), 2) << "py ignored";
    EXPECT_LE(coincidences(base, sequence(kind, 1, 10, 10 + 65536)), 2) << "py high bits";
  }
}

// ---------------------------------------------------------------------------------------
// Stratification

TEST(StratifiedSampler, EachStratumOfEach1DDimensionHoldsOneSamplePerRound) {
  for (uint32_t spp : {1u, 2u, 5u, 12u, 16u, 27u, 64u, 1000u}) {
    auto s = make_sampler(SamplerKind::Stratified, 3, spp);
    for (auto [px, py] : {std::pair{0u, 0u}, {3u, 9u}, {1023u, 767u}}) {
      for (uint64_t round : {0, 1, 5}) {
        for (uint32_t dim : {0u, 1u, 2u, 3u, 7u, 9u, 33u, 257u}) {
          EXPECT_TRUE(one_per_stratum(points_1d(*s, px, py, round * spp, spp, dim), spp))
              << "spp " << spp << " pixel " << px << "," << py << " round " << round << " dim "
              << dim;
        }
      }
    }
  }
}

TEST(StratifiedSampler, TwoDimensionalRequestsAreMultiJittered) {
  // 2D requests: one sample per cell of the most square nx x ny = spp grid, and one per
  // stratum of spp strata along each axis.
  for (uint32_t spp : {1u, 2u, 6u, 7u, 16u, 24u, 64u, 100u}) {
    uint32_t nx = 1;
    for (uint32_t f = 1; f * f <= spp; ++f) nx = spp % f == 0 ? f : nx;
    const uint32_t ny = spp / nx;
    auto s = make_sampler(SamplerKind::Stratified, 11, spp);
    for (uint64_t round : {0, 2}) {
      for (uint32_t dim : {0u, 3u, 12u, 300u}) {
        const std::vector<Vec2> pts = points_2d(*s, 5, 6, round * spp, spp, dim);
        std::vector<float> xs, ys;
        for (Vec2 p : pts) {
          xs.push_back(p.x);
          ys.push_back(p.y);
        }
        const std::string where = "spp " + std::to_string(spp) + " dim " + std::to_string(dim);
        EXPECT_TRUE(one_per_cell(pts, nx, ny)) << where;
        EXPECT_TRUE(one_per_stratum(xs, spp)) << where;
        EXPECT_TRUE(one_per_stratum(ys, spp)) << where;
      }
    }
  }
}

TEST(StratifiedSampler, DimensionsAndRoundsArePermutedIndependently) {
  // With 16 strata a shared permutation would repeat exactly; independent ones coincide with
  // probability 1/16! per pair.
  const uint32_t spp = 16;
  auto s = make_sampler(SamplerKind::Stratified, 8, spp);
  auto strata = [&](uint64_t round, uint32_t dim) {
    std::vector<int> out;
    for (float v : points_1d(*s, 1, 2, round * spp, spp, dim)) out.push_back(int(v * spp));
    return out;
  };
  for (uint32_t d = 0; d < 10; ++d) {
    for (uint32_t e = d + 1; e < 10; ++e) EXPECT_NE(strata(0, d), strata(0, e)) << d << " " << e;
    EXPECT_NE(strata(0, d), strata(1, d)) << "round 1 reuses round 0's permutation, dim " << d;
    EXPECT_NE(strata(1, d), strata(2, d)) << "round 2 reuses round 1's permutation, dim " << d;
  }
}

TEST(SobolSampler, EveryDimensionPairIsA02NetOverTheFirstPowerOfTwoSamples) {
  for (uint64_t seed : {0ULL, 7ULL}) {
    auto s = make_sampler(SamplerKind::Sobol, seed, 1);
    for (auto [px, py] : {std::pair{0u, 0u}, {1u, 0u}, {17u, 33u}, {640u, 480u}, {65535u, 9u}}) {
      for (uint32_t dim : {0u, 2u, 5u, 6u, 12u, 101u, 1000u}) {
        for (int m = 4; m <= 8; ++m) {
          const uint32_t n = 1u << m;
          EXPECT_TRUE(is_02_net(points_2d(*s, px, py, 0, n, dim), m))
              << "seed " << seed << " pixel " << px << "," << py << " dim " << dim << " m " << m;
          // Any aligned block of 2^m samples is a net too (here the third block).
          EXPECT_TRUE(is_02_net(points_2d(*s, px, py, 3 * n, n, dim), m))
              << "block 3, seed " << seed << " dim " << dim << " m " << m;
          EXPECT_TRUE(one_per_stratum(points_1d(*s, px, py, 0, n, dim), n))
              << "1D, seed " << seed << " dim " << dim << " m " << m;
        }
      }
    }
  }
}

TEST(HammersleySampler, EachRoundOfPowerOfTwoSamplesIsA02Net) {
  for (int m : {4, 6, 8}) {
    const uint32_t spp = 1u << m;
    auto s = make_sampler(SamplerKind::Hammersley, 21, spp);
    for (uint64_t round : {0, 1, 3}) {
      for (auto [px, py] : {std::pair{0u, 0u}, {9u, 2u}}) {
        const std::vector<Vec2> pts = points_2d(*s, px, py, round * spp, spp, 0);
        EXPECT_TRUE(is_02_net(pts, m)) << "m " << m << " round " << round;
        if (round > 0) {
          const std::vector<Vec2> first = points_2d(*s, px, py, 0, spp, 0);
          EXPECT_NE(first[0].y, pts[0].y) << "round " << round << " is not rescrambled";
        }
      }
    }
  }
}

TEST(HaltonSampler, FirstPowerOfBaseSamplesStratifyEachDimension) {
  for (uint64_t seed : {0ULL, 4ULL, 12345ULL}) {
    auto s = make_sampler(SamplerKind::Halton, seed, 1);
    for (int dim : {0, 1, 2, 3, 4, 5, 6, 7, 100, 255}) {
      const uint32_t base = nth_prime(dim);
      uint32_t n = base;
      while (static_cast<uint64_t>(n) * base <= 20000) n *= base;
      for (auto [px, py] : {std::pair{0u, 0u}, {31u, 7u}, {1u, 0u}, {640u, 480u}}) {
        EXPECT_TRUE(one_per_stratum(points_1d(*s, px, py, 0, n, dim), n))
            << "seed " << seed << " dim " << dim << " base " << base << " n " << n;
      }
    }
  }
  auto s = make_sampler(SamplerKind::Halton, 4, 1);
  // The first 2^a 3^b points of dimensions (0, 1) fill a 2^a x 3^b grid, one per cell.
  for (auto [a, b] : {std::pair{3, 2}, {4, 3}, {6, 4}}) {
    const uint32_t nx = 1u << a, ny = static_cast<uint32_t>(std::pow(3, b));
    EXPECT_TRUE(one_per_cell(points_2d(*s, 2, 8, 0, nx * ny, 0), nx, ny)) << nx << "x" << ny;
  }
}

// ---------------------------------------------------------------------------------------
// Statistics

/// RMSE over 256 pixels of the N = 256 sample estimate of the integral of x e^(xy) over the
/// unit square (= e - 2), with the 2D requests at dimension `dim`.
double integration_rmse(SamplerKind kind, uint32_t dim) {
  const uint32_t n = 256;
  auto s = make_sampler(kind, 2024, n);
  const double exact = std::exp(1.0) - 2;
  double sum_sq = 0;
  for (uint32_t pixel = 0; pixel < 256; ++pixel) {
    double sum = 0;
    for (const Vec2 p : points_2d(*s, pixel % 16, pixel / 16, 0, n, dim)) {
      sum += p.x * std::exp(static_cast<double>(p.x) * p.y);
    }
    sum_sq += (sum / n - exact) * (sum / n - exact);
  }
  return std::sqrt(sum_sq / 256);
}

TEST(Sampler, QuasiRandomSamplersIntegrateASmoothFunctionFarBetterThanIndependent) {
  // Var[x e^(xy)] = (e^2 - 1) / 8 - (e - 2)^2, so independent sampling has RMSE sigma / 16 at
  // N = 256. A measured RMSE over 256 pixels has a relative standard deviation of about
  // 1 / sqrt(2 * 256) = 4.4%, so [0.8, 1.2] sigma / 16 is a 4.5-sigma window for independent,
  // and a bound of 0.25 (0.5) sigma / 16 lies 17 (11) standard deviations below what a sampler
  // no better than independent would measure. The looser bound is for Halton and Hammersley at
  // bounce 1, whose bases (43..53) exceed sqrt(256): there their 2D projection is stratified
  // along each axis but not jointly, which helps the additive part of the integrand only.
  const double e = std::exp(1.0);
  const double sigma = std::sqrt((e * e - 1) / 8 - (e - 2) * (e - 2));
  const double independent_rmse = sigma / 16;
  const uint32_t low_dims[] = {dims::kPixel, dims::bounce(0) + dims::kLightPoint};
  const uint32_t deep_dim = dims::bounce(1) + dims::kBsdfDir;
  for (uint32_t dim : {low_dims[0], low_dims[1], deep_dim}) {
    const double reference = integration_rmse(SamplerKind::Independent, dim);
    EXPECT_GT(reference, 0.8 * independent_rmse) << "dim " << dim;
    EXPECT_LT(reference, 1.2 * independent_rmse) << "dim " << dim;
    for (SamplerKind kind : {SamplerKind::Stratified, SamplerKind::Halton, SamplerKind::Hammersley,
                             SamplerKind::Sobol}) {
      const bool radical_inverse = kind == SamplerKind::Halton || kind == SamplerKind::Hammersley;
      const double margin = dim == deep_dim && radical_inverse ? 0.5 : 0.25;
      const double rmse = integration_rmse(kind, dim);
      EXPECT_LT(rmse, margin * independent_rmse)
          << name(kind) << " dim " << dim << ": RMSE " << rmse << " vs independent " << reference;
    }
  }
}

TEST(Sampler, OnePixelsDimensionsStayUncorrelatedOverManyIndices) {
  // The photon passes draw every photon from one "pixel": each dimension under one key, over
  // hundreds of thousands of indices. Any dependence between two dimensions under that key
  // is then a bias that no photon count removes (a one-round Owen hash tried for speed left
  // the a = 0.5 furnace 1.9% high at 512k photons for one seed). Correlation of every pair of
  // the first 26 dimensions (1D and 2D requests as the integrators make them) over 2^19
  // indices, 8 seeds: as for independent uniforms, r sqrt(n) would be standard normal, and
  // |z| > 5.5 has probability 1e-4 over all 8 x 325 pairs.
  const int n = 1 << 19, kDims = 26;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    auto s = make_sampler(SamplerKind::Sobol, seed * 0x9e3779b97f4a7c15ULL, 16);
    std::vector<double> products(kDims * kDims, 0.0);
    float v[kDims];
    for (int i = 0; i < n; ++i) {
      s->start(0, 0, static_cast<uint64_t>(i));
      v[0] = s->next_1d();
      Vec2 p = s->next_2d();
      v[1] = p.x;
      v[2] = p.y;
      v[3] = s->next_1d();
      p = s->next_2d();
      v[4] = p.x;
      v[5] = p.y;
      v[6] = s->next_1d();
      v[7] = s->next_1d();
      for (int d = 8; d < kDims; d += 2) {
        s->seek(static_cast<uint32_t>(d));
        p = s->next_2d();
        v[d] = p.x;
        v[d + 1] = p.y;
      }
      for (int a = 0; a < kDims; ++a)
        for (int b = a + 1; b < kDims; ++b) products[a * kDims + b] += (v[a] - 0.5) * (v[b] - 0.5);
    }
    for (int a = 0; a < kDims; ++a)
      for (int b = a + 1; b < kDims; ++b) {
        const double r = products[a * kDims + b] / n * 12;  // Var(u) = 1/12
        EXPECT_LT(std::fabs(r) * std::sqrt(double(n)), 5.5)
            << "seed " << seed << " dims " << a << "," << b << ": r = " << r;
      }
  }
}

TEST(Sampler, DimensionsOfOneSampleAreUncorrelated) {
  // For dimension pairs (d, d+1) and (d, d+8) of a 3-bounce path, the correlation coefficient
  // r = 12 mean((x - 1/2)(y - 1/2)) (uniform marginals have mean 1/2, variance 1/12) over 4096
  // pixels x 16 samples. Samples of one pixel are stratified, not independent, so the z-test
  // uses the spread of the 4096 per-pixel means: pixels are independent under H0.
  // alpha = 1e-4, Sidak-corrected over every pair of every sampler.
  //
  // The per-pixel coefficient must also not spread much more than for independent samples
  // (variance 1/16): a dimension that is a function of another within each pixel (say, one
  // unshuffled sample index behind two dimensions) cancels out over pixels but gives a variance
  // ratio near 9. The bound 2.5 leaves room for Sobol's Owen-scrambled index shuffle, which
  // pairs samples and so inherently doubles the variance of the coarsest digit (measured: 1.6-1.7).
  const uint32_t bounces = 3, samples = 16, side = 64;
  const uint32_t n_dims = dims::bounce(bounces);
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  for (uint32_t d = 0; d + 1 < n_dims; ++d) pairs.push_back({d, d + 1});
  for (uint32_t d = 0; d + 8 < n_dims; ++d) pairs.push_back({d, d + 8});
  const double alpha = test::sidak(1e-4, static_cast<int>(pairs.size()) * kKindCount);
  for (SamplerKind kind : kKinds) {
    auto s = make_sampler(kind, 77, samples);
    std::vector<std::vector<double>> per_pixel(pairs.size());
    for (uint32_t pixel = 0; pixel < side * side; ++pixel) {
      std::vector<double> acc(pairs.size(), 0.0);
      for (uint32_t i = 0; i < samples; ++i) {
        const std::vector<float> v = draw_path(*s, pixel % side, pixel / side, i, bounces);
        for (size_t k = 0; k < pairs.size(); ++k) {
          acc[k] += 12 * (v[pairs[k].first] - 0.5) * (v[pairs[k].second] - 0.5);
        }
      }
      for (size_t k = 0; k < pairs.size(); ++k) per_pixel[k].push_back(acc[k] / samples);
    }
    for (size_t k = 0; k < pairs.size(); ++k) {
      const test::MeanVar mv = test::mean_var(per_pixel[k]);
      const double z = mv.mean / mv.standard_error();
      const std::string where = name(kind) + " dims " + std::to_string(pairs[k].first) + "," +
                                std::to_string(pairs[k].second);
      EXPECT_GT(test::z_two_sided_p(z), alpha) << where << ": r = " << mv.mean << ", z = " << z;
      EXPECT_LT(mv.var * samples, 2.5) << where << ": per-pixel r spreads like a dependence";
    }
  }
}

/// The variance of the mean of f at one independent uniform point in each of n equal strata of
/// [0, 1): the sum over strata of each stratum's variance of f, over n^2 (Simpson's rule).
double stratified_variance(double (*f)(double), uint32_t n) {
  const int steps = 2000;  // even
  double sum = 0;
  for (uint32_t j = 0; j < n; ++j) {
    const double a = static_cast<double>(j) / n, h = 1.0 / n / steps;
    auto mean_over_stratum = [&](auto g) {
      double acc = g(a) + g(a + 1.0 / n);
      for (int i = 1; i < steps; ++i) acc += (i % 2 ? 4 : 2) * g(a + i * h);
      return acc * h / 3 * n;
    };
    const double mean = mean_over_stratum(f);
    sum += mean_over_stratum([&](double x) { return (f(x) - mean) * (f(x) - mean); });
  }
  return sum / (static_cast<double>(n) * n);
}

TEST(SobolSampler, EstimatesHaveNearlyTheVarianceOfStratifiedSampling) {
  // A nested uniform (Owen) scramble of a (0,m,1)-net puts one point in each of the 2^m strata,
  // uniform within it and independent of the others (the points' digits past m lie in disjoint
  // subtrees of the digit tree, each with its own flips): the estimate of a 1D integral has
  // exactly the variance of stratified sampling. The same holds for each coordinate of a 2D
  // request, and with independent scrambles the x and y parts of an additive integrand
  // f(x) + g(y) are uncorrelated, so their variances add. The two-round hash correlates the
  // flips of related nodes a little (about +5% at 16 samples, measured): the variance must be
  // within 10% of stratified sampling's, 9 standard errors of the chi-square ratio over 16384
  // pixels (sqrt(2 / 16384) = 1.1%); measured: 0.995-1.06, the largest at 16 samples.
  auto f = [](double x) { return x * std::exp(x); };  // integral 1
  auto g = [](double y) { return std::sin(3 * y); };  // integral (1 - cos 3) / 3
  const double integral_f = 1, integral_g = (1 - std::cos(3.0)) / 3;
  const uint32_t side = 128, pixels = side * side;
  const int ms[] = {2, 4, 6};
  const uint32_t dims_[] = {0, 10, 200};  // 200: past the memoised dimensions
  auto s = make_sampler(SamplerKind::Sobol, 5, 1);
  for (int m : ms) {
    const uint32_t n = 1u << m;
    const double var_1d = stratified_variance(f, n), var_2d = var_1d + stratified_variance(g, n);
    for (uint32_t dim : dims_) {
      double ss_1d = 0, ss_2d = 0;
      for (uint32_t pixel = 0; pixel < pixels; ++pixel) {
        double sum_1d = 0, sum_2d = 0;
        for (uint32_t i = 0; i < n; ++i) {
          s->start(pixel % side, pixel / side, i);
          s->seek(dim);
          sum_1d += f(s->next_1d());
          s->seek(dim);
          const Vec2 p = s->next_2d();
          sum_2d += f(p.x) + g(p.y);
        }
        ss_1d += (sum_1d / n - integral_f) * (sum_1d / n - integral_f);
        ss_2d += (sum_2d / n - integral_f - integral_g) * (sum_2d / n - integral_f - integral_g);
      }
      for (auto [what, ss, var] :
           {std::tuple{"1D", ss_1d, var_1d}, {"2D f(x) + g(y)", ss_2d, var_2d}}) {
        const double ratio = ss / pixels / var;
        EXPECT_LT(std::fabs(ratio - 1), 0.10)
            << what << " m " << m << " dim " << dim << ": variance " << ss / pixels
            << " vs stratified " << var << " (ratio " << ratio << ")";
      }
    }
  }
}

TEST(Sampler, ValuesHaveFullFloatResolution) {
  // 65536 values of one dimension (one per pixel): uniform 24-bit values collide in about
  // n^2 / 2^25 = 128 pairs, so fewer than 65000 distinct values means coarser quantisation
  // (at 2^-16 resolution about 24000 would collide).
  for (SamplerKind kind : kKinds) {
    auto s = make_sampler(kind, 3, 16);
    for (uint32_t dim : {0u, 1u, 2u, 7u, 100u, 255u, 300u}) {
      std::vector<float> v;
      for (uint32_t pixel = 0; pixel < 65536; ++pixel) {
        s->start(pixel % 256, pixel / 256, 1);
        s->seek(dim);
        v.push_back(s->next_1d());
      }
      std::sort(v.begin(), v.end());
      const auto distinct = std::unique(v.begin(), v.end()) - v.begin();
      EXPECT_GT(distinct, 65000) << name(kind) << " dim " << dim;
    }
  }
}

TEST(Sampler, TwoDimensionalOutputIsUniformOverPixels) {
  // One point per pixel over 128 x 128 pixels for each (sample index, 2D dimension) below, in
  // 16 x 16 bins (64 expected per bin): pixels are independent, so Pearson's chi-square
  // applies; a sampler whose pixels share points (or a biased one) fails it. alpha = 0.01,
  // Sidak-corrected over samplers x configurations.
  const std::pair<uint64_t, uint32_t> configs[] = {
      {0, dims::kPixel},
      {5, dims::bounce(0) + dims::kLightPoint},
      {21, dims::bounce(2) + dims::kBsdfDir},  // second round for spp = 16
      {3, 300},                                // past the Halton prime table
  };
  const uint32_t side = 128, bins = 16;
  const double alpha = test::sidak(0.01, kKindCount * static_cast<int>(std::size(configs)));
  for (SamplerKind kind : kKinds) {
    auto s = make_sampler(kind, 31337, 16);
    for (auto [index, dim] : configs) {
      std::vector<double> observed(bins * bins, 0.0);
      for (uint32_t pixel = 0; pixel < side * side; ++pixel) {
        s->start(pixel % side, pixel / side, index);
        s->seek(dim);
        const Vec2 p = s->next_2d();
        ++observed[static_cast<size_t>(p.y * bins) * bins + static_cast<size_t>(p.x * bins)];
      }
      const std::vector<double> expected(bins * bins, double(side * side) / (bins * bins));
      const test::ChiSquareResult r = test::chi_square(observed, expected);
      EXPECT_GT(r.p_value, alpha) << name(kind) << " index " << index << " dim " << dim << ": "
                                  << r.message;
    }
  }
}

}  // namespace
}  // namespace caustic
