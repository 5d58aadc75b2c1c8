// Cost of the samplers of core/sampler.h per draw, single thread, through the Sampler
// interface exactly as the integrators use it (one virtual call per request).
//
// Pixels are visited as the render driver does (passes/render.cpp, Driver::run_round): a
// 16 x 16 tile, every sample index of a pixel before the next pixel. For each sampler kind:
//
//   1d      ns per next_1d: start, then 32 next_1d from dimension 0 (start amortised over 32)
//   2d      ns per next_2d: start, then 16 next_2d from dimension 0
//   vertex  ns per path vertex: start + the requests of one glossy bounce as passes/shading.h makes
//           them (seek, 1D light choice, 2D light point, seek, 1D lobe, 2D direction, seek,
//           1D roulette)
//   batch8  ns per path vertex when the draws of one bounce are made for 8 samples of a pixel
//           at once (batch_bounce, as passes/path.cpp makes them for a packet of paths)
//   path    ns per path of 4 bounces: start, 2D pixel position, then the requests of bounces
//           0..3 (one start for five vertices' worth of draws)
//
// Each figure is the best of `--repeats` runs (default 7); the checksum (XOR of every value's
// bits) keeps the compiler from dropping the work and changes whenever the values change.
//
// usage: bench_sampler [--spp N] [--repeats R]
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "core/sampler.h"

using namespace caustic;

namespace {

constexpr uint32_t kTile = 16;

inline uint32_t bits(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
inline uint32_t bits(Vec2 v) { return bits(v.x) ^ (bits(v.y) * 3u); }

/// The draws of bounce k at a glossy vertex (which reads the lobe choice too), as
/// passes/shading.h (sample_direct_light, continue_path) makes them.
inline uint32_t bounce_draws(Sampler& s, uint32_t k) {
  const uint32_t b = dims::bounce(k);
  uint32_t h = 0;
  s.seek(b + dims::kLightChoice);
  h ^= bits(s.next_1d());
  h ^= bits(s.next_2d());
  s.seek(b + dims::kBsdfLobe);
  h ^= bits(s.next_1d()) * 5u;
  h ^= bits(s.next_2d()) * 7u;
  s.seek(b + dims::kRoulette);
  h ^= bits(s.next_1d()) * 9u;
  return h;
}

struct Result {
  double ns = std::numeric_limits<double>::infinity();
  uint32_t checksum = 0;
};

/// Runs `body(sampler, px, py, index)` over the tile x spp and returns ns per unit of work
/// (`units_per_call` units per body call), best of `repeats`.
template <typename Body>
Result measure(Sampler& s, uint32_t spp, int repeats, double units_per_call, Body body) {
  Result r;
  for (int rep = 0; rep < repeats; ++rep) {
    uint32_t h = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (uint32_t py = 0; py < kTile; ++py)
      for (uint32_t px = 0; px < kTile; ++px)
        for (uint32_t i = 0; i < spp; ++i) h ^= body(s, px, py, static_cast<uint64_t>(i)) + i;
    const auto t1 = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count() /
                      (static_cast<double>(kTile) * kTile * spp * units_per_call);
    if (ns < r.ns) r.ns = ns;
    r.checksum = h;  // identical every repeat (deterministic samplers)
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  uint32_t spp = 64;
  int repeats = 7;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--spp" && a + 1 < argc) {
      spp = static_cast<uint32_t>(std::strtoul(argv[++a], nullptr, 10));
    } else if (arg == "--repeats" && a + 1 < argc) {
      repeats = std::atoi(argv[++a]);
    } else {
      std::fprintf(stderr, "usage: bench_sampler [--spp N] [--repeats R]\n");
      return 2;
    }
  }
  if (spp == 0 || repeats < 1) {
    std::fprintf(stderr, "bench_sampler: --spp and --repeats must be at least 1\n");
    return 2;
  }
  std::printf("bench_sampler: %ux%u pixels x %u spp, best of %d, one thread (ns)\n", kTile, kTile,
              spp, repeats);
  std::printf("%-12s %8s %8s %8s %8s %8s   %s\n", "sampler", "1d", "2d", "vertex", "batch8",
              "path4", "checksum");
  const SamplerKind kinds[] = {SamplerKind::Independent, SamplerKind::Stratified,
                               SamplerKind::Halton, SamplerKind::Hammersley, SamplerKind::Sobol};
  for (SamplerKind kind : kinds) {
    auto s = make_sampler(kind, 0, spp);
    const Result r1 =
        measure(*s, spp, repeats, 32, [](Sampler& s, uint32_t px, uint32_t py, uint64_t i) {
          s.start(px, py, i);
          uint32_t h = 0;
          for (int d = 0; d < 32; ++d) h ^= bits(s.next_1d()) * (2u * d + 1u);
          return h;
        });
    const Result r2 =
        measure(*s, spp, repeats, 16, [](Sampler& s, uint32_t px, uint32_t py, uint64_t i) {
          s.start(px, py, i);
          uint32_t h = 0;
          for (int d = 0; d < 16; ++d) h ^= bits(s.next_2d()) * (2u * d + 1u);
          return h;
        });
    const Result rv =
        measure(*s, spp, repeats, 1, [](Sampler& s, uint32_t px, uint32_t py, uint64_t i) {
          s.start(px, py, i);
          return bounce_draws(s, 0);
        });
    const Result rb =
        measure(*s, spp, repeats, 1, [](Sampler& s, uint32_t px, uint32_t py, uint64_t i) {
          if (i % 8 != 0) return 0u;  // sample i does the draws of samples i .. i + 7
          std::array<SampleId, 8> ids;
          for (uint32_t l = 0; l < 8; ++l) ids[l] = {px, py, i + l};
          std::array<BounceNumbers, 8> n;
          s.batch_bounce(ids, dims::bounce(0), n);
          uint32_t h = 0;
          for (int l = 0; l < 8; ++l)
            h ^= (bits(n[l].light_choice) ^ bits(n[l].light_point) ^ bits(n[l].lobe) * 5u ^
                  bits(n[l].dir) * 7u ^ bits(n[l].roulette) * 9u) *
                 (2u * l + 1u);
          return h;
        });
    const Result rp =
        measure(*s, spp, repeats, 1, [](Sampler& s, uint32_t px, uint32_t py, uint64_t i) {
          s.start(px, py, i);
          s.seek(dims::kPixel);
          uint32_t h = bits(s.next_2d());
          for (uint32_t k = 0; k < 4; ++k) h ^= bounce_draws(s, k) * (2u * k + 3u);
          return h;
        });
    const uint32_t checksum =
        r1.checksum ^ (r2.checksum * 3u) ^ (rv.checksum * 5u) ^ (rp.checksum * 7u);
    std::printf("%-12s %8.2f %8.2f %8.2f %8.2f %8.2f   %08x\n",
                std::string(sampler_kind_name(kind)).c_str(), r1.ns, r2.ns, rv.ns, rb.ns, rp.ns,
                checksum);
  }
  return 0;
}
