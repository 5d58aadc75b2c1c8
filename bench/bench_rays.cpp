// Path tracer throughput as a fraction of raw Embree, measured in one run on the same scene
// and thread count: the path tracer's rays per second (camera + bounce + shadow rays, with
// all shading, sampling and film work) against rtcIntersect1/rtcOccluded1 on rays of the
// same kinds and in the same proportions (camera rays, cosine-distributed bounce rays from
// uniformly chosen surface points, shadow rays to points on the lights).
//
// usage: bench_rays [SCENE.gltf] [--width W] [--spp N]   (target ratio: >= 0.7)
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/rng.h"
#include "core/stats.h"
#include "core/warp.h"
#include "passes/pass.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

struct RawRays {
  std::vector<Ray> camera, bounce, shadow;
};

RawRays make_rays(const Scene& scene, const PerspectiveCamera& cam, const RayCounts& mix, uint64_t total) {
  RawRays r;
  Pcg32 rng(99);
  double scale = static_cast<double>(total) / std::max<uint64_t>(mix.total(), 1);
  size_t nc = static_cast<size_t>(mix.camera * scale), nb = static_cast<size_t>(mix.bounce * scale),
         ns = static_cast<size_t>(mix.shadow * scale);
  for (size_t i = 0; i < nc; ++i) {
    size_t px = i % (cam.width() * cam.height());
    r.camera.push_back(cam.generate({px % cam.width() + rng.next_float(), px / cam.width() + rng.next_float()}));
  }
  const auto& tris = scene.triangles();
  std::vector<double> areas;
  for (const auto& t : tris) areas.push_back(t.area);
  Distribution1D pick(areas);
  auto surface_point = [&](Vec3& p, Vec3& n, Vec3& err) {
    auto k = pick.sample(rng.next_float());
    const TriangleData& t = tris[k.index];
    Vec2 b = warp::uniform_triangle(rng.next_2d());
    p = t.p0 + t.e1 * b.y + t.e2 * (1 - b.x - b.y);
    n = t.ng;
    err = (vabs(t.p0) + vabs(t.e1) + vabs(t.e2)) * 1e-6f;
  };
  for (size_t i = 0; i < nb; ++i) {
    Vec3 p, n, err;
    surface_point(p, n, err);
    if (rng.next_float() < 0.5f) n = -n;
    Vec3 w = Frame(n).to_world(warp::cosine_hemisphere(rng.next_2d()));
    r.bounce.push_back({offset_ray_origin(p, err, n, w), w, kInf});
  }
  for (size_t i = 0; i < ns; ++i) {
    Vec3 p, n, err;
    surface_point(p, n, err);
    auto ls = scene.lights().sample_li(p, rng.next_float(), rng.next_2d());
    Vec3 target = ls ? ls->p_light : p + n;
    Vec3 o = offset_ray_origin(p, err, n, target - p);
    Vec3 d = target - o;
    float len = length(d);
    r.shadow.push_back({o, d / std::max(len, 1e-20f), len * (1 - 1e-4f)});
  }
  return r;
}

double trace_raw(const Scene& scene, const RawRays& rays) {
  std::atomic<uint64_t> hits{0};
  Timer t;
  auto run = [&](const std::vector<Ray>& v, bool shadow) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, v.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
      uint64_t h = 0;
      for (size_t i = r.begin(); i != r.end(); ++i) {
        if (shadow)
          h += scene.occluded(v[i]);
        else
          h += scene.intersect(v[i]).has_value();
      }
      hits += h;
    });
  };
  run(rays.camera, false);
  run(rays.bounce, false);
  run(rays.shadow, true);
  double s = t.seconds();
  if (hits.load() == 0) std::fprintf(stderr, "bench_rays: warning: no raw ray hit anything\n");
  return (rays.camera.size() + rays.bounce.size() + rays.shadow.size()) / s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(CAUSTIC_SOURCE_DIR) + "/scenes/cornell-box/cornell-box.gltf";
  int width = 256;
  uint32_t spp = 16;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--width") && i + 1 < argc)
      width = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--spp") && i + 1 < argc)
      spp = static_cast<uint32_t>(std::atoi(argv[++i]));
    else
      path = argv[i];
  }
  SceneData data = load_gltf(path);
  Camera c = data.cameras.front();
  Scene scene(std::move(data));
  PerspectiveCamera cam(c, width, width);
  RenderOptions opt;
  opt.method = Method::Path;
  opt.spp = spp;
  opt.quiet = true;
  render(scene, cam, opt);  // warm-up: page in the BVH and the code
  RenderResult res = render(scene, cam, opt);
  RawRays raw = make_rays(scene, cam, res.rays, res.rays.total());
  trace_raw(scene, raw);  // warm-up
  // The machine's speed drifts (shared cores, hypervisor steal): alternate the two, and take
  // each one's fastest of `rounds` runs (the run least disturbed) and the median ratio.
  const int rounds = 7;
  std::vector<double> path_rates, raw_rates, ratios;
  for (int r = 0; r < rounds; ++r) {
    Timer t;
    RenderResult rr = render(scene, cam, opt);
    path_rates.push_back(rr.rays.total() / t.seconds());
    raw_rates.push_back(trace_raw(scene, raw));
    ratios.push_back(path_rates.back() / raw_rates.back());
  }
  auto best = [](std::vector<double> v) { return *std::max_element(v.begin(), v.end()); };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf("scene: %s\n", path.c_str());
  std::printf("path tracer: %.3f Mrays/s best of %d (%llu rays: %llu camera, %llu bounce, %llu shadow)\n",
              best(path_rates) * 1e-6, rounds, static_cast<unsigned long long>(res.rays.total()),
              static_cast<unsigned long long>(res.rays.camera), static_cast<unsigned long long>(res.rays.bounce),
              static_cast<unsigned long long>(res.rays.shadow));
  std::printf("raw embree:  %.3f Mrays/s best of %d (same mix)\n", best(raw_rates) * 1e-6, rounds);
  std::printf("ratio path/raw: %.3f best/best, %.3f median of %d alternating pairs (range %.3f..%.3f) (target >= 0.7)\n",
              best(path_rates) / best(raw_rates), median(ratios), rounds,
              *std::min_element(ratios.begin(), ratios.end()), best(ratios));
  return 0;
}
