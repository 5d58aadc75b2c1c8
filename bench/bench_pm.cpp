// Photon mapping against path tracing, measured in one run on the two Cornell boxes:
//  1. a long `path` render is the reference (4096 spp);
//  2. time to reach a relative-MSE target: `pm` along a ladder of effort (photons and spp
//     doubling, irradiance cache on) and `path` at 1, 2, 4, ... spp; for each method the
//     wall time of the first (cheapest) render that reaches the target; printed as path / pm;
//  3. the irradiance cache's speed-up at equal error: the cached pm render (200k photons, 4x16
//     gather, at 4 and 16 spp) against brute-force final gathering (cache off, same photons
//     and spp) with 4, 8, 16, ... gather rays per sample: the cheapest brute-force render at
//     or below the cached render's error; whole-render and final-gathering time ratios.
// Times are whole renders (photon shooting, kD-trees, radiance photons, overture, image).
// relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 0.01), emitter pixels out.
//
// usage: bench_pm [--size PX] [--ref-spp N] [--scene NAME]...   (default: 128, 4096, both boxes)
#include <tbb/info.h>

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "passes/pass.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

struct Run {
  double seconds = 0, rel_mse = 0;
  RenderResult result;
  /// The final-gathering stages alone: the cache's overture plus the image pass.
  double gathering() const {
    return result.stats.seconds("pm: cache overture") +
           result.stats.seconds("pm: gathering (image pass)");
  }
};

Run run(const Scene& scene, const PerspectiveCamera& cam, const RenderOptions& o, const Film* ref) {
  Timer t;
  Run r{0, 0, render(scene, cam, o)};
  r.seconds = t.seconds();
  if (ref) r.rel_mse = relative_mse(r.result.film, *ref);
  return r;
}

struct Point {
  std::string what;
  double seconds, rel_mse, gathering = 0;
};

/// The cheapest point at or below the target, or nullptr.
const Point* first_below(const std::vector<Point>& pts, double target) {
  const Point* best = nullptr;
  for (const Point& p : pts)
    if (p.rel_mse <= target && (!best || p.seconds < best->seconds)) best = &p;
  return best;
}

RenderOptions pm_rung(int i) {
  RenderOptions o;
  o.method = Method::Pm;
  o.quiet = true;
  o.seed = 21;
  o.pm.global_photons = 50000u << i;
  o.pm.caustic_photons = 25000u << i;
  o.spp = 4u << i;
  return o;
}

void bench_scene(const std::string& name, int size, uint32_t ref_spp) {
  const std::string file =
      std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + name + "/" + name + ".gltf";
  SceneData data = load_gltf(file);
  Camera c = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera cam(c, size, size);

  RenderOptions ro;
  ro.method = Method::Path;
  ro.spp = ref_spp;
  ro.seed = 12345;
  ro.quiet = true;
  Run ref = run(scene, cam, ro, nullptr);
  std::printf("\n%s, %dx%d: reference path %u spp in %.1f s\n", name.c_str(), size, size, ref_spp,
              ref.seconds);
  const Film& rf = ref.result.film;

  std::vector<Point> path_pts, pm_pts;
  for (uint32_t spp = 1; spp <= 1024; spp *= 2) {
    RenderOptions o;
    o.method = Method::Path;
    o.spp = spp;
    o.seed = 77;
    o.quiet = true;
    Run r = run(scene, cam, o, &rf);
    path_pts.push_back({"path " + std::to_string(spp) + " spp", r.seconds, r.rel_mse});
    std::printf("  path %5u spp:                          %7.2f s  relMSE %.5f\n", spp, r.seconds,
                r.rel_mse);
    if (r.rel_mse < 0.002) break;
  }
  for (int i = 0; i < 5; ++i) {
    RenderOptions o = pm_rung(i);
    Run r = run(scene, cam, o, &rf);
    pm_pts.push_back({"pm " + std::to_string(o.pm.global_photons / 1000) + "k photons " +
                          std::to_string(o.spp) + " spp",
                      r.seconds, r.rel_mse});
    std::printf("  pm %4lluk photons %4u spp, 4x16 gather: %7.2f s  relMSE %.5f\n",
                static_cast<unsigned long long>(o.pm.global_photons / 1000), o.spp, r.seconds,
                r.rel_mse);
  }
  for (double target : {0.02, 0.01, 0.005}) {
    const Point* a = first_below(path_pts, target);
    const Point* b = first_below(pm_pts, target);
    if (a && b)
      std::printf("  relMSE target %.3f: path %.2f s (%s), pm %.2f s (%s): path / pm = %.2f\n",
                  target, a->seconds, a->what.c_str(), b->seconds, b->what.c_str(),
                  a->seconds / b->seconds);
    else
      std::printf("  relMSE target %.3f: %s does not reach it on this ladder\n", target,
                  a ? "pm" : "path");
  }

  // Irradiance cache against brute force at equal error: 200k photons, 4 and 16 spp.
  for (uint32_t spp : {4u, 16u}) {
    RenderOptions oc = pm_rung(2);
    oc.spp = spp;
    Run cached = run(scene, cam, oc, &rf);
    auto js = cached.result.stats.to_json();
    std::printf(
        "  cache, %2u spp, 4x16 gather: %.0f records, %.1f%% of Lambertian first hits "
        "interpolated: %.2f s, "
        "relMSE %.5f (gathering %.2f s)\n",
        spp, js["pm.cache.records"]["value"].get<double>(),
        100 * js["pm.cache.interpolated_fraction"]["value"].get<double>(), cached.seconds,
        cached.rel_mse, cached.gathering());
    std::vector<Point> bf;
    for (uint32_t rays : {4u, 8u, 16u, 32u, 64u, 128u, 256u}) {
      RenderOptions o = oc;
      o.pm.irradiance_cache = false;
      o.pm.gather_theta = rays >= 16 ? rays / 16 : 1;  // 1x4, 1x8, 1x16, 2x16, 4x16, ...
      o.pm.gather_phi = rays / o.pm.gather_theta;
      Run r = run(scene, cam, o, &rf);
      bf.push_back(
          {"brute force " + std::to_string(rays) + " rays", r.seconds, r.rel_mse, r.gathering()});
      std::printf(
          "    brute force, %3u gather rays/sample: %7.2f s  relMSE %.5f  (gathering %.2f s)\n",
          rays, r.seconds, r.rel_mse, r.gathering());
      if (r.rel_mse <= cached.rel_mse) break;
    }
    const Point* equal = first_below(bf, cached.rel_mse);
    if (equal)
      std::printf(
          "    irradiance cache speed-up at equal error (%s), %u spp: whole render %.2f, final "
          "gathering %.2f\n",
          equal->what.c_str(), spp, equal->seconds / cached.seconds,
          equal->gathering / cached.gathering());
    else
      std::printf(
          "    irradiance cache, %u spp: brute force up to 256 rays/sample stays above the cached "
          "error; "
          "speed-up > %.2f (whole render), > %.2f (final gathering)\n",
          spp, bf.back().seconds / cached.seconds, bf.back().gathering / cached.gathering());
  }
}

}  // namespace

int main(int argc, char** argv) {
  int size = 128;
  uint32_t ref_spp = 4096;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--size" && i + 1 < argc)
      size = std::atoi(argv[++i]);
    else if (a == "--ref-spp" && i + 1 < argc)
      ref_spp = static_cast<uint32_t>(std::atoi(argv[++i]));
    else if (a == "--scene" && i + 1 < argc)
      scenes.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_pm [--size PX] [--ref-spp N] [--scene NAME]...\n");
      return 2;
    }
  }
  if (scenes.empty()) scenes = {"cornell-box", "cornell-diffuse"};
  std::printf("bench_pm: %d threads, Release; relMSE against a %u-spp path render\n",
              tbb::info::default_concurrency(), ref_spp);
  for (const std::string& s : scenes) bench_scene(s, size, ref_spp);
  return 0;
}
