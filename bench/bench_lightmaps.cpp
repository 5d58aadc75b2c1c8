// Lightmaps, measured in one run:
//  1. baking: atlas (texel areas) seconds, photon shooting with hit records, bake seconds and
//     bytes per texel, at several texel budgets, on the diffuse Cornell box;
//  2. rendering: `lightmap` against `pm` (and `pm --gather-source lightmap`), each along a
//     ladder of photons (doubling, 64k-texel lightmaps, 16 spp), timed as whole renders
//     (shooting, atlas, bake, kD-trees, radiance photons, cache, image), with the relMSE of
//     each against a long `path` render (the reference).
// relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 0.01), emitter pixels out
// (as bench_pm).
//
// usage: bench_lightmaps [--size PX] [--ref-spp N] [--spp N] [--scene NAME]   (default: 128, 4096,
// 16, cornell-diffuse)
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "lightmaps/lightmap.h"
#include "passes/pass.h"
#include "photon/shoot.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {}  // namespace

int main(int argc, char** argv) {
  int size = 128;
  uint32_t ref_spp = 4096, spp = 16;
  std::string name = "cornell-diffuse";
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--size")
      size = std::atoi(argv[i + 1]);
    else if (a == "--ref-spp")
      ref_spp = static_cast<uint32_t>(std::atoi(argv[i + 1]));
    else if (a == "--scene")
      name = argv[i + 1];
    else if (a == "--spp")
      spp = static_cast<uint32_t>(std::atoi(argv[i + 1]));
  }
  const std::string path =
      std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + name + "/" + name + ".gltf";
  Scene scene(load_gltf(path));
  PerspectiveCamera cam(scene.data().cameras[0], size, size);

  std::printf("== baking (%s, 1M global photons, seed 0)\n", name.c_str());
  std::printf("%10s %10s %10s %12s %10s %10s %14s\n", "budget", "texels", "texels/m", "atlas s",
              "shoot s", "bake s", "bytes/texel");
  for (uint64_t budget : {16384ull, 65536ull, 262144ull, 1048576ull}) {
    LightmapOptions lo;
    lo.atlas.texel_budget = budget;
    lo.filter_radius = 1;
    Timer ta;
    Lightmaps maps(scene.data(), lo);
    double atlas_s = ta.seconds();
    ShootOptions so;
    so.global_photons = 1000000;
    so.record_hits = true;
    so.quiet = true;
    ShootResult shot = shoot_photons(scene, so);
    BakeStats b = maps.bake(shot.global.photons, shot.global.hits);
    std::printf("%10llu %10llu %10.1f %12.4f %10.3f %10.4f %14.1f\n",
                static_cast<unsigned long long>(budget),
                static_cast<unsigned long long>(maps.texels()), maps.atlas().texels_per_meter,
                atlas_s, shot.global.seconds, b.seconds, maps.bytes_per_texel());
  }

  std::printf("\n== rendering (%dx%d, %u spp; reference: path %u spp)\n", size, size, spp, ref_spp);
  RenderOptions ro;
  ro.method = Method::Path;
  ro.spp = ref_spp;
  ro.quiet = true;
  ro.seed = 99;
  Timer tr;
  RenderResult ref = render(scene, cam, ro);
  std::printf("reference: %.1f s\n", tr.seconds());
  std::printf("%-28s %10s %10s %10s\n", "method", "photons", "seconds", "relMSE");
  struct Variant {
    const char* label;
    Method method;
    GatherSource source;
  };
  for (Variant v : {Variant{"lightmap", Method::Lightmap, GatherSource::Photons},
                    Variant{"pm", Method::Pm, GatherSource::Photons},
                    Variant{"pm --gather-source lightmap", Method::Pm, GatherSource::Lightmap}})
    for (int i = 0; i < 5; ++i) {
      RenderOptions o;
      o.method = v.method;
      o.pm.gather_source = v.source;
      o.pm.global_photons = 100000u << i;
      o.pm.caustic_photons = 50000u << i;
      o.spp = spp;
      o.quiet = true;
      o.seed = 21;
      Timer t;
      RenderResult r = render(scene, cam, o);
      double s = t.seconds();
      std::printf("%-28s %10llu %10.2f %10.5f\n", v.label,
                  static_cast<unsigned long long>(o.pm.global_photons), s,
                  relative_mse(r.film, ref.film));
    }
  return 0;
}
