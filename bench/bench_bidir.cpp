// Bidirectional methods' costs, measured within one run (bench/README.md):
//  1. bdpt's connections (shadow and connection rays) per second as a fraction of path's
//     shadow rays per second, and rays per second in all, on the same scene and image (the
//     renders alternate, best of --repeats);
//  2. vcm's merging structure: the hash grid of passes/vertex_grid.h against the photon maps'
//     FLANN kD-tree (photon/photon_map.h) on one iteration's light vertices of the same scene,
//     build time and radius queries at the camera paths' first hits, with the same photons
//     found by both.
//
// usage: bench_bidir [SCENE.gltf] [--width W] [--spp N] [--repeats R] [--radius METRES]
//        defaults: scenes/cornell-box, 128 x 128, 16 spp, 3 repeats, vcm's default radius
#include <tbb/parallel_for.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/stats.h"
#include "passes/bidir.h"
#include "passes/pass.h"
#include "passes/vertex_grid.h"
#include "photon/photon_map.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

struct Args {
  std::string scene = std::string(CAUSTIC_SOURCE_DIR) + "/scenes/cornell-box/cornell-box.gltf";
  int width = 128;
  uint32_t spp = 16;
  int repeats = 3;
  float radius = 0;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&] {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_bidir: %s needs a value\n", s.c_str());
        std::exit(2);
      }
      return std::string(argv[++i]);
    };
    if (s == "--width")
      a.width = std::stoi(next());
    else if (s == "--spp")
      a.spp = static_cast<uint32_t>(std::stoul(next()));
    else if (s == "--repeats")
      a.repeats = std::stoi(next());
    else if (s == "--radius")
      a.radius = std::stof(next());
    else if (s[0] != '-')
      a.scene = s;
    else {
      std::fprintf(stderr,
                   "usage: bench_bidir [SCENE.gltf] [--width W] [--spp N] [--repeats R] "
                   "[--radius METRES]\n");
      std::exit(2);
    }
  }
  return a;
}

struct Rates {
  double seconds = 1e30;
  RayCounts rays;
};

Rates best_render(const Scene& scene, const PerspectiveCamera& camera, Method m, uint32_t spp,
                  int repeats) {
  Rates best;
  for (int r = 0; r < repeats; ++r) {
    RenderOptions o;
    o.method = m;
    o.spp = spp;
    o.quiet = true;
    const RenderResult res = render(scene, camera, o);
    const double s = res.stats.seconds("render");
    if (s < best.seconds) best = {s, res.rays};
  }
  return best;
}

void connection_rate(const Scene& scene, const PerspectiveCamera& camera, const Args& a) {
  Rates path, bdpt;
  for (int r = 0; r < a.repeats; ++r) {  // alternating, so that both see the same load
    const Rates p = best_render(scene, camera, Method::Path, a.spp, 1);
    const Rates b = best_render(scene, camera, Method::Bdpt, a.spp, 1);
    if (p.seconds < path.seconds) path = p;
    if (b.seconds < bdpt.seconds) bdpt = b;
  }
  const double path_shadow = path.rays.shadow / path.seconds,
               path_all = path.rays.total() / path.seconds;
  const double bdpt_shadow = bdpt.rays.shadow / bdpt.seconds,
               bdpt_all = bdpt.rays.total() / bdpt.seconds;
  std::printf("1. connections per second (%d x %d, %u spp, best of %d)\n", camera.width(),
              camera.height(), a.spp, a.repeats);
  std::printf("   path: %.3f s, shadow rays %.3g/s, all rays %.3g/s, %.2f shadow rays per sample\n",
              path.seconds, path_shadow, path_all,
              double(path.rays.shadow) / (double(a.spp) * camera.width() * camera.height()));
  std::printf("   bdpt: %.3f s, connections %.3g/s, all rays %.3g/s, %.2f connections per sample\n",
              bdpt.seconds, bdpt_shadow, bdpt_all,
              double(bdpt.rays.shadow) / (double(a.spp) * camera.width() * camera.height()));
  std::printf("   bdpt connections/s over path shadow rays/s: %.3f (all rays: %.3f)\n",
              bdpt_shadow / path_shadow, bdpt_all / path_all);
}

void merge_structures(const Scene& scene, const PerspectiveCamera& camera, const Args& a) {
  BidirSetup b{scene, camera};
  b.merge = true;
  const float r = a.radius > 0 ? a.radius : kVcmRadiusFraction * length(scene.bounds().extent());
  std::vector<LightVertex> vertices;
  std::vector<Splat> splats;
  std::vector<Vec3> queries;
  RayCounts rays;
  auto sampler = make_sampler(SamplerKind::Sobol, 1, 1);
  for (int y = 0; y < camera.height(); ++y)
    for (int x = 0; x < camera.width(); ++x) {
      sampler->start(x, y, 0);
      trace_light_path(b, *sampler, vertices, splats, rays);
      if (auto hit = scene.intersect(camera.generate({x + 0.5f, y + 0.5f})))
        queries.push_back(hit->p);
    }
  std::printf("2. merging structures: %zu light vertices, %zu queries, radius %.4g m\n",
              vertices.size(), queries.size(), r);
  double grid_build = 1e30, grid_query = 1e30, tree_build = 1e30, tree_query = 1e30;
  uint64_t grid_found = 0, tree_found = 0;
  for (int rep = 0; rep < a.repeats; ++rep) {
    Timer t;
    LightVertexGrid grid;
    grid.build(vertices, r);
    grid_build = std::min(grid_build, t.seconds());
    Timer q;
    uint64_t found = 0;
    for (const Vec3& p : queries) grid.query(p, [&](const LightVertex&, float) { ++found; });
    grid_query = std::min(grid_query, q.seconds());
    grid_found = found;

    Timer tb;
    std::vector<Photon> photons(vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
      photons[i].position = vertices[i].p;
      photons[i].power = Color(static_cast<float>(i));  // the vertex, exactly (i < 2^24)
    }
    PhotonMap map(std::move(photons));
    tree_build = std::min(tree_build, tb.seconds());
    Timer tq;
    PhotonQuery pq;
    found = 0;
    for (const Vec3& p : queries) found += pq.radius(map, p, r).size();
    tree_query = std::min(tree_query, tq.seconds());
    tree_found = found;
  }
  std::printf("   hash grid: build %.2f ms, queries %.2f ms (%.1f ns each), %llu found\n",
              grid_build * 1e3, grid_query * 1e3, grid_query / queries.size() * 1e9,
              static_cast<unsigned long long>(grid_found));
  std::printf("   kD-tree:   build %.2f ms, queries %.2f ms (%.1f ns each), %llu found\n",
              tree_build * 1e3, tree_query * 1e3, tree_query / queries.size() * 1e9,
              static_cast<unsigned long long>(tree_found));
  std::printf("   kD-tree over hash grid: build %.2fx, queries %.2fx, build + queries %.2fx%s\n",
              tree_build / grid_build, tree_query / grid_query,
              (tree_build + tree_query) / (grid_build + grid_query),
              grid_found == tree_found ? "" : "  (FOUND COUNTS DIFFER)");
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  SceneData data = load_gltf(a.scene);
  const Camera cam = data.cameras.front();
  Scene scene(std::move(data));
  const double aspect = cam.aspect > 0 ? cam.aspect : 1.0;
  PerspectiveCamera camera(cam, a.width, static_cast<int>(std::lround(a.width / aspect)));
  std::printf("bench_bidir: %s\n", a.scene.c_str());
  connection_rate(scene, camera, a);
  merge_structures(scene, camera, a);
  return 0;
}
