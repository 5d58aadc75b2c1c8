// sppm's photon passes against the plain shooting pass: photon paths traced per second in an
// sppm render (shooting, the pass's kD-tree and the visible-point update all counted) as a
// fraction of shoot_photons' own rate on the same passes (same counts, same pass seeds), and
// the update's cost (the pass's kD-tree and every pixel's radius query) per photon kept (the
// non-direct photons, which next-event estimation does not count). The two alternate
// `--repeats` times on a possibly shared machine; the best time of each is used.
//
// usage: bench_sppm [SCENE.gltf] [--size N] [--photons N] [--passes P] [--spp S] [--repeats R]
//   defaults: scenes/cornell-box/cornell-box.gltf, 128x128, 100000 photons, 4 passes, 1 spp, 3
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/stats.h"
#include "passes/pass.h"
#include "photon/progressive.h"
#include "photon/shoot.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

struct Args {
  std::string scene = std::string(CAUSTIC_SOURCE_DIR) + "/scenes/cornell-box/cornell-box.gltf";
  int size = 128;
  uint64_t photons = 100000, passes = 4, repeats = 3;
  uint32_t spp = 1;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "bench_sppm: %s\n", why);
  std::fprintf(stderr,
               "usage: bench_sppm [SCENE.gltf] [--size N] [--photons N] [--passes P] [--spp S] "
               "[--repeats R]\n");
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&](uint64_t lo, uint64_t hi) -> uint64_t {
      if (i + 1 >= argc) usage((s + " needs a value").c_str());
      char* end = nullptr;
      const uint64_t v = std::strtoull(argv[++i], &end, 10);
      if (*end != '\0' || v < lo || v > hi) usage((s + ": out of range or not a number").c_str());
      return v;
    };
    if (s == "--size")
      a.size = static_cast<int>(value(1, 4096));
    else if (s == "--photons")
      a.photons = value(1, 1u << 30);
    else if (s == "--passes")
      a.passes = value(1, 1000);
    else if (s == "--spp")
      a.spp = static_cast<uint32_t>(value(1, 1024));
    else if (s == "--repeats")
      a.repeats = value(1, 100);
    else if (!s.empty() && s[0] != '-')
      a.scene = s;
    else
      usage(("unknown argument " + s).c_str());
  }
  return a;
}

/// The plain shooting pass on the sppm render's passes: seconds and paths emitted.
std::pair<double, uint64_t> plain_shooting(const Scene& scene, const RenderOptions& o) {
  Timer t;
  uint64_t emitted = 0;
  for (uint64_t pass = 1; pass <= o.passes; ++pass) {
    ShootOptions so;
    so.global_photons = o.pm.global_photons;
    so.max_depth = o.max_depth;
    so.sampler = o.sampler;
    so.seed = progressive_pass_seed(o.seed, pass);
    so.quiet = true;
    emitted += shoot_photons(scene, so).global.emitted;
  }
  return {t.seconds(), emitted};
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  SceneData data = load_gltf(a.scene);
  if (data.cameras.empty()) usage("the scene has no camera");
  const Camera c = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera cam(c, a.size, a.size);

  RenderOptions o;
  o.method = Method::Sppm;
  o.spp = a.spp;
  o.passes = static_cast<uint32_t>(a.passes);
  o.pm.global_photons = a.photons;
  o.seed = 5;
  o.quiet = true;
  o.validate();

  double best_plain = 1e30, best_sppm_photons = 1e30, best_update = 1e30;
  uint64_t emitted_plain = 0, emitted_sppm = 0;
  double kept = 0;
  for (uint64_t r = 0; r < a.repeats; ++r) {
    const auto [plain_s, plain_n] = plain_shooting(scene, o);
    best_plain = std::min(best_plain, plain_s);
    emitted_plain = plain_n;
    const RenderResult res = render(scene, cam, o);
    const double shoot = res.stats.seconds("sppm: photon shooting");
    const double update = res.stats.seconds("sppm: photon gathering");
    best_sppm_photons = std::min(best_sppm_photons, shoot + update);
    best_update = std::min(best_update, update);
    emitted_sppm = static_cast<uint64_t>(res.stats.value("sppm.photons_emitted").value_or(0));
    kept = res.stats.value("sppm.photons_gathered").value_or(0);
    std::fprintf(stderr, "repeat %llu: plain shooting %.3f s, sppm photon passes %.3f s\n",
                 static_cast<unsigned long long>(r + 1), plain_s, shoot + update);
  }
  if (emitted_plain != emitted_sppm)
    std::fprintf(stderr, "bench_sppm: warning: %llu paths emitted by sppm, %llu by shooting\n",
                 static_cast<unsigned long long>(emitted_sppm),
                 static_cast<unsigned long long>(emitted_plain));
  const double plain_rate = static_cast<double>(emitted_plain) / best_plain;
  const double sppm_rate = static_cast<double>(emitted_sppm) / best_sppm_photons;
  std::printf("scene %s, %dx%d, %u spp, %llu passes of %llu photons, best of %llu\n",
              a.scene.c_str(), a.size, a.size, a.spp, static_cast<unsigned long long>(a.passes),
              static_cast<unsigned long long>(a.photons),
              static_cast<unsigned long long>(a.repeats));
  std::printf("  plain shooting:        %.3f s, %.3g photon paths/s\n", best_plain, plain_rate);
  std::printf("  sppm photon passes:    %.3f s, %.3g photon paths/s (shooting, kD-tree, update)\n",
              best_sppm_photons, sppm_rate);
  std::printf("  ratio sppm / plain:    %.3f (target >= 0.8)\n", sppm_rate / plain_rate);
  if (kept > 0)
    std::printf("  update (tree + query): %.3f s, %.1f ns per kept photon (%.3g kept)\n",
                best_update, 1e9 * best_update / kept, kept);
  return 0;
}
