// Path tracer throughput as a fraction of raw Embree, measured in one run on the same scene
// and thread count: the path tracer's rays per second (camera + bounce + shadow rays, with
// all shading, sampling and film work) against rtcIntersect1/rtcOccluded1 on rays of the
// same kinds and in the same proportions (camera rays, cosine-distributed bounce rays from
// uniformly chosen surface points, shadow rays to points on the lights).
//
// usage: bench_rays [SCENE.gltf] [--width W] [--spp N]   (target ratio: >= 0.7)
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <bit>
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

RawRays make_rays(const Scene& scene, const PerspectiveCamera& cam, const RayCounts& mix,
                  uint64_t total) {
  RawRays r;
  Pcg32 rng(99);
  double scale = static_cast<double>(total) / std::max<uint64_t>(mix.total(), 1);
  size_t nc = static_cast<size_t>(mix.camera * scale), nb = static_cast<size_t>(mix.bounce * scale),
         ns = static_cast<size_t>(mix.shadow * scale);
  for (size_t i = 0; i < nc; ++i) {
    size_t px = i % (cam.width() * cam.height());
    r.camera.push_back(
        cam.generate({px % cam.width() + rng.next_float(), px / cam.width() + rng.next_float()}));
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
    auto ls = scene.lights().sample_li(p, rng.next_2d());
    Vec3 target = ls ? ls->p_light : p + n;
    Vec3 o = offset_ray_origin(p, err, n, target - p);
    Vec3 d = target - o;
    float len = length(d);
    r.shadow.push_back({o, d / std::max(len, 1e-20f), len * (1 - 1e-4f)});
  }
  return r;
}

RTCRayHit to_rayhit(const Ray& r) {
  RTCRayHit rh;
  fill_ray(rh.ray, r);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

/// How the raw rays are traced: bare Embree calls on ready-made RTCRayHit / RTCRay structs
/// (the baseline), or through Scene::intersect / Scene::occluded, which add the hit
/// reconstruction (point, error bound, normals, uv) every integrator needs.
enum class RawMode { Bare, Scene };

struct RawTimes {
  double camera = 0, bounce = 0, shadow = 0;
  double total() const { return camera + bounce + shadow; }
};

RawTimes trace_raw(const Scene& scene, const RawRays& rays, RawMode mode) {
  std::atomic<uint64_t> hits{0};
  RTCScene rtc = scene.embree_scene();
  auto run = [&](const std::vector<Ray>& v, bool shadow) {
    Timer t;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, v.size(), 4096),
                      [&](const tbb::blocked_range<size_t>& r) {
                        uint64_t h = 0;
                        RTCIntersectContext ctx;
                        rtcInitIntersectContext(&ctx);
                        for (size_t i = r.begin(); i != r.end(); ++i) {
                          if (mode == RawMode::Scene) {
                            h += shadow ? scene.occluded(v[i]) : scene.intersect(v[i]).has_value();
                          } else if (shadow) {
                            RTCRay ray = to_rayhit(v[i]).ray;
                            rtcOccluded1(rtc, &ctx, &ray);
                            h += ray.tfar < 0;
                          } else {
                            RTCRayHit rh = to_rayhit(v[i]);
                            rtcIntersect1(rtc, &ctx, &rh);
                            h += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
                          }
                        }
                        hits += h;
                      });
    return t.seconds();
  };
  RawTimes times;
  times.camera = run(rays.camera, false);
  times.bounce = run(rays.bounce, false);
  times.shadow = run(rays.shadow, true);
  if (hits.load() == 0) std::fprintf(stderr, "bench_rays: warning: no raw ray hit anything\n");
  return times;
}

/// Seconds to trace shadow rays as packets of 8 consecutive rays (rtcOccluded8, incoherent),
/// as the path tracer traces them.
double trace_shadow_packets(const Scene& scene, const std::vector<Ray>& v) {
  std::atomic<uint64_t> blocked{0};
  Timer t;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, v.size() / 8, 512), [&](const tbb::blocked_range<size_t>& r) {
        uint64_t b = 0;
        for (size_t p = r.begin(); p != r.end(); ++p) {
          alignas(32) int valid[8];
          RTCRay8 packet;
          fill_ray8(packet, valid, std::span(v).subspan(8 * p, 8));
          b += static_cast<uint64_t>(std::popcount(scene.occluded_lanes(packet, 0xffu)));
        }
        blocked += b;
      });
  return t.seconds();
}

/// Seconds to trace rays as packets of 8 consecutive rays (rtcIntersect8 with the coherent or
/// the incoherent flag): camera rays as the path tracer traces them, and bounce rays to show
/// what packets would do for incoherent rays.
double trace_packets(const Scene& scene, const std::vector<Ray>& v, bool coherent) {
  RTCScene rtc = scene.embree_scene();
  std::atomic<uint64_t> hits{0};
  Timer t;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, v.size() / 8, 512), [&](const tbb::blocked_range<size_t>& r) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags =
            coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
        uint64_t h = 0;
        alignas(32) int valid[8];
        for (size_t p = r.begin(); p != r.end(); ++p) {
          RTCRayHit8 rh;
          fill_ray8(rh.ray, valid, std::span(v).subspan(8 * p, 8));
          for (int k = 0; k < 8; ++k) {
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcIntersect8(valid, rtc, &ctx, &rh);
          for (int k = 0; k < 8; ++k) h += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        }
        hits += h;
      });
  return t.seconds();
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(CAUSTIC_SOURCE_DIR) + "/scenes/cornell-box/cornell-box.gltf";
  int width = 256;
  uint32_t spp = 16;
  Traversal traversal = Traversal::Robust;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--width") && i + 1 < argc)
      width = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--spp") && i + 1 < argc)
      spp = static_cast<uint32_t>(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--traversal") && i + 1 < argc)
      traversal = parse_traversal(argv[++i]);
    else
      path = argv[i];
  }
  SceneData data = load_gltf(path);
  Camera c = data.cameras.front();
  Scene scene(std::move(data), traversal);
  PerspectiveCamera cam(c, width, width);
  RenderOptions opt;
  opt.method = Method::Path;
  opt.spp = spp;
  opt.quiet = true;
  render(scene, cam, opt);  // warm-up: page in the BVH and the code
  RenderResult res = render(scene, cam, opt);
  RawRays raw = make_rays(scene, cam, res.rays, res.rays.total());
  const double raw_count =
      static_cast<double>(raw.camera.size() + raw.bounce.size() + raw.shadow.size());
  trace_raw(scene, raw, RawMode::Bare);  // warm-up
  // The machine's speed drifts (shared cores, hypervisor steal): alternate the three, and take
  // each one's fastest of `rounds` runs (the run least disturbed) and the median ratio.
  const int rounds = 7;
  std::vector<double> path_rates, raw_rates, scene_rates, ratios;
  RawTimes best_bare;
  best_bare.camera = best_bare.bounce = best_bare.shadow = kInf;
  for (int r = 0; r < rounds; ++r) {
    Timer t;
    RenderResult rr = render(scene, cam, opt);
    path_rates.push_back(rr.rays.total() / t.seconds());
    RawTimes bare = trace_raw(scene, raw, RawMode::Bare);
    raw_rates.push_back(raw_count / bare.total());
    scene_rates.push_back(raw_count / trace_raw(scene, raw, RawMode::Scene).total());
    ratios.push_back(path_rates.back() / raw_rates.back());
    best_bare.camera = std::min(best_bare.camera, bare.camera);
    best_bare.bounce = std::min(best_bare.bounce, bare.bounce);
    best_bare.shadow = std::min(best_bare.shadow, bare.shadow);
  }
  double best_packets = kInf, best_bounce_packets = kInf, best_shadow_packets = kInf;
  for (int r = 0; r < rounds; ++r) {
    best_packets = std::min(best_packets, trace_packets(scene, raw.camera, true));
    best_bounce_packets = std::min(best_bounce_packets, trace_packets(scene, raw.bounce, false));
    best_shadow_packets = std::min(best_shadow_packets, trace_shadow_packets(scene, raw.shadow));
  }
  auto best = [](std::vector<double> v) { return *std::max_element(v.begin(), v.end()); };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto mrays = [](double n, double s) { return n / s * 1e-6; };
  std::printf("scene: %s, %dx%d, %u spp, %d threads, %s traversal\n", path.c_str(), width, width,
              spp, tbb::this_task_arena::max_concurrency(),
              std::string(traversal_name(traversal)).c_str());
  std::printf(
      "path tracer: %.3f Mrays/s best of %d (%llu rays: %llu camera, %llu bounce, %llu shadow)\n",
      best(path_rates) * 1e-6, rounds, static_cast<unsigned long long>(res.rays.total()),
      static_cast<unsigned long long>(res.rays.camera),
      static_cast<unsigned long long>(res.rays.bounce),
      static_cast<unsigned long long>(res.rays.shadow));
  std::printf(
      "raw embree:  %.3f Mrays/s best of %d (same mix; camera %.2f, bounce %.2f, shadow %.2f "
      "Mrays/s)\n",
      best(raw_rates) * 1e-6, rounds, mrays(raw.camera.size(), best_bare.camera),
      mrays(raw.bounce.size(), best_bare.bounce), mrays(raw.shadow.size(), best_bare.shadow));
  std::printf("raw embree camera rays as coherent 8-ray packets: %.2f Mrays/s best of %d\n",
              mrays(raw.camera.size() / 8 * 8, best_packets), rounds);
  std::printf("raw embree bounce rays as 8-ray packets: %.2f Mrays/s best of %d\n",
              mrays(raw.bounce.size() / 8 * 8, best_bounce_packets), rounds);
  std::printf(
      "raw embree shadow rays as 8-ray packets (Scene::occluded_lanes): %.2f Mrays/s best of %d\n",
      mrays(raw.shadow.size() / 8 * 8, best_shadow_packets), rounds);
  std::printf("embree + hit reconstruction (Scene::intersect/occluded): %.3f Mrays/s best of %d\n",
              best(scene_rates) * 1e-6, rounds);
  std::printf(
      "ratio path/raw: %.3f best/best, %.3f median of %d alternating pairs (range %.3f..%.3f) "
      "(target >= 0.7)\n",
      best(path_rates) / best(raw_rates), median(ratios), rounds,
      *std::min_element(ratios.begin(), ratios.end()), best(ratios));
  std::printf("ratio path/(embree + hit reconstruction): %.3f best/best\n",
              best(path_rates) / best(scene_rates));
  return 0;
}
