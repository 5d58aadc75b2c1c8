// Photon shooting throughput: for each map (global, caustic, shadow) shot on its own, photon
// paths emitted per second and photons stored per second, rays per emitted photon, bytes per
// stored photon and the map's size. (kD-tree build and query figures live elsewhere.)
//
// usage: bench_photons [SCENE.gltf] [--global N] [--caustic N] [--shadow N] [--seed S]
//   defaults: scenes/cornell-box/cornell-box.gltf, 1M global, 200k caustic, 1M shadow photons
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "photon/shoot.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

struct MapRun {
  const char* name;
  uint64_t ShootOptions::*target;
  PhotonSet ShootResult::*set;
  uint64_t photons;
};

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(CAUSTIC_SOURCE_DIR) + "/scenes/cornell-box/cornell-box.gltf";
  MapRun runs[] = {
      {"global", &ShootOptions::global_photons, &ShootResult::global, 1000000},
      {"caustic", &ShootOptions::caustic_photons, &ShootResult::caustic, 200000},
      {"shadow", &ShootOptions::shadow_photons, &ShootResult::shadow, 1000000},
  };
  uint64_t seed = 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> uint64_t {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_photons: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::strtoull(argv[++i], nullptr, 10);
    };
    if (a == "--global")
      runs[0].photons = value();
    else if (a == "--caustic")
      runs[1].photons = value();
    else if (a == "--shadow")
      runs[2].photons = value();
    else if (a == "--seed")
      seed = value();
    else if (!a.empty() && a[0] != '-')
      path = a;
    else {
      std::fprintf(
          stderr,
          "usage: bench_photons [SCENE.gltf] [--global N] [--caustic N] [--shadow N] [--seed S]\n");
      return 2;
    }
  }
  Scene scene(load_gltf(path));
  std::printf("photon shooting on %s (%zu triangles, %zu lights)\n", path.c_str(),
              scene.triangles().size(), scene.lights().lights().size());
  std::printf("%-8s %10s %10s %8s %12s %12s %10s %10s\n", "map", "emitted", "stored", "seconds",
              "emitted/s", "stored/s", "rays/path", "map MiB");
  for (const MapRun& run : runs) {
    if (run.photons == 0) continue;
    ShootOptions o;
    o.*run.target = run.photons;
    o.seed = seed;
    o.quiet = true;
    ShootResult r = shoot_photons(scene, o);
    const PhotonSet& s = r.*run.set;
    double rays =
        r.stats.to_json()[std::string("photons.") + run.name + ".rays"]["value"].get<double>();
    double secs = std::max(s.seconds, 1e-9);
    std::printf("%-8s %10llu %10zu %8.3f %12.4g %12.4g %10.3f %10.2f\n", run.name,
                static_cast<unsigned long long>(s.emitted), s.photons.size(), s.seconds,
                s.emitted / secs, s.photons.size() / secs, s.emitted ? rays / s.emitted : 0.0,
                s.photons.size() * sizeof(Photon) / (1024.0 * 1024.0));
    if (!s.note.empty()) std::printf("  note: %s\n", s.note.c_str());
  }
  std::printf("bytes per stored photon: %zu\n", sizeof(Photon));
  return 0;
}
