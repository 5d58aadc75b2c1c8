// The scene analysis, measured in one run:
//  1. its share of a default render: analysis seconds / the default `caustic render` (pm,
//     512 x 512, 16 spp, the default scene), target under 5%;
//  2. the shadow-map cost model against this machine: measured microseconds per occlusion
//     ray (one thread, rays from visible points to light samples) and per shadow-photon vote
//     (k = 16, maps of 10k / 100k / 1M photons), next to the model's figures;
//  3. what `auto` saves over everything `on` on the diffuse-only Cornell box at equal error:
//     wall time of both renders and their relative MSE against the Mitsuba reference
//     (../shared/refs/cornell-diffuse, 256 x 256), with the same photons, spp and seed.
//
// usage: bench_analysis [--quick]   (--quick: 256 x 256 default render for item 1)
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "core/rng.h"
#include "passes/plan.h"
#include "photon/shadow_vote.h"
#include "photon/shoot.h"
#include "scenes/loader.h"

using namespace caustic;

namespace {

std::string scene_file(const char* name) {
  return std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + name + "/" + name + ".gltf";
}

/// A grid of n x n quads (2 n^2 triangles) as a wavy floor under the Cornell box's light.
SceneData with_tessellated_floor(SceneData s, int n) {
  const uint32_t mat = s.triangles.front().material;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      auto at = [&](int a, int b) {
        float x = -1 + 2.0f * a / n, z = -1 + 2.0f * b / n;
        return Vec3(x, 0.002f + 0.001f * std::sin(40.0f * x) * std::cos(40.0f * z), z);
      };
      uint32_t base = static_cast<uint32_t>(s.positions.size());
      for (Vec3 q : {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)}) {
        s.positions.push_back(q);
        s.normals.push_back({});
        s.uvs.push_back({});
      }
      s.triangles.push_back({{base, base + 3, base + 2}, mat, false, false});
      s.triangles.push_back({{base, base + 2, base + 1}, mat, false, false});
    }
  return s;
}

void cost_model_row(const char* what, const Scene& scene, const PerspectiveCamera& camera) {
  // Occlusion rays from the first hits of camera rays to light samples.
  Pcg32 rng(7);
  std::vector<Ray> rays;
  for (int i = 0; rays.size() < 200000 && i < 2000000; ++i) {
    Ray r =
        camera.generate({rng.next_float() * camera.width(), rng.next_float() * camera.height()});
    auto hit = scene.intersect(r);
    if (!hit) continue;
    auto ls = scene.lights().sample_li(hit->p, rng.next_2d());
    if (!ls || ls->delta) continue;
    rays.push_back(Scene::spawn_to(*hit, ls->p_light, ls->n_light, ls->p_light_error));
  }
  Timer t;
  size_t blocked = 0;
  for (const Ray& r : rays) blocked += scene.occluded(r);
  const double ray_us = 1e6 * t.seconds() / std::max<size_t>(1, rays.size());
  AnalysisOptions ao;
  SceneAnalysis a = analyse_scene(scene, camera, ao);
  std::printf("  %-34s %8zu tris: occlusion ray %.3f us measured, %.3f us model (%zu%% blocked)\n",
              what, scene.triangles().size(), ray_us, a.pilot.shadow_ray_cost_us,
              rays.empty() ? size_t(0) : 100 * blocked / rays.size());
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;

  // 1. The analysis's share of a default render.
  {
    SceneData data = load_gltf(scene_file("cornell-box"));
    Camera cam = data.cameras.front();
    Scene scene(std::move(data));
    const int size = quick ? 256 : 512;
    PerspectiveCamera camera(cam, size, size);
    RenderOptions opt;
    opt.method = Method::Pm;
    opt.quiet = true;
    Timer total;
    Stats plan;
    plan_maps(scene, camera, opt, {}, plan);
    const double analysis = plan.seconds("analysis");
    render(scene, camera, opt);
    const double seconds = total.seconds();
    std::printf(
        "1. analysis share of the default render (pm %dx%d, 16 spp, default scene, all threads):\n",
        size, size);
    std::printf("   analysis %.3f s of %.2f s = %.2f%% (target < 5%%)\n", analysis, seconds,
                100 * analysis / seconds);
  }

  // 2. The shadow-map cost model, one thread.
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    std::printf("2. shadow-map cost model vs this machine (one thread):\n");
    for (const char* name : {"cornell-diffuse", "cornell-box"}) {
      SceneData data = load_gltf(scene_file(name));
      Camera cam = data.cameras.front();
      Scene scene(std::move(data));
      PerspectiveCamera camera(cam, 256, 256);
      cost_model_row(name, scene, camera);
    }
    for (int n : {100, 300}) {
      SceneData data = with_tessellated_floor(load_gltf(scene_file("cornell-diffuse")), n);
      Camera cam = data.cameras.front();
      Scene scene(std::move(data));
      PerspectiveCamera camera(cam, 256, 256);
      cost_model_row(("cornell-diffuse + " + std::to_string(2 * n * n) + "-triangle floor").c_str(),
                     scene, camera);
    }
    SceneData data = load_gltf(scene_file("cornell-box"));
    Camera cam = data.cameras.front();
    Scene scene(std::move(data));
    PerspectiveCamera camera(cam, 256, 256);
    for (uint64_t photons : {10000ULL, 100000ULL, 1000000ULL}) {
      ShootOptions so;
      so.shadow_photons = photons;
      so.quiet = true;
      ShootResult shot = shoot_photons(scene, so);
      const size_t stored = shot.shadow.photons.size();
      PhotonMap map(std::move(shot.shadow.photons));
      Pcg32 rng(3);
      std::vector<std::pair<Vec3, Vec3>> points;
      while (points.size() < 100000) {
        auto hit =
            scene.intersect(camera.generate({rng.next_float() * 256, rng.next_float() * 256}));
        if (hit) points.push_back({hit->p, hit->ns});
      }
      const float radius = 0.05f * length(scene.bounds().extent());
      Timer t;
      size_t unanimous = 0;
      for (auto [p, n] : points)
        unanimous += shadow_vote(map, p, n, 16, radius) != ShadowVote::Undecided;
      const double vote_us = 1e6 * t.seconds() / points.size();
      AnalysisOptions ao;
      ao.shadow_map_photons = stored;
      SceneAnalysis a = analyse_scene(scene, camera, ao);
      std::printf(
          "  shadow vote, k = 16, %8zu photons: %.3f us measured, %.3f us model (%zu%% "
          "unanimous)\n",
          stored, vote_us, a.pilot.shadow_vote_cost_us, 100 * unanimous / points.size());
    }
  }

  // 3. auto against everything on, on the diffuse-only box, at equal settings.
  {
    const std::string ref_path =
        std::string(CAUSTIC_SOURCE_DIR) + "/tests/data/refs/cornell-diffuse/cornell-diffuse.exr";
    SceneData data = load_gltf(std::string(CAUSTIC_SOURCE_DIR) +
                               "/tests/data/refs/cornell-diffuse/cornell-diffuse.gltf");
    Image ref = read_image(ref_path);
    Camera cam = data.cameras.front();
    Scene scene(std::move(data));
    PerspectiveCamera camera(cam, ref.width, ref.height);
    std::printf(
        "3. auto vs all on, cornell-diffuse %dx%d, pm, 16 spp, 200k global photons (all "
        "threads):\n",
        ref.width, ref.height);
    double secs[2] = {0, 0}, err[2] = {0, 0};
    for (int pass = 0; pass < 2; ++pass)
      for (int forced = 0; forced < 2; ++forced) {
        RenderOptions opt;
        opt.method = Method::Pm;
        opt.quiet = true;
        opt.seed = 11;
        MapModes modes;
        if (forced)
          modes.caustic_map = modes.global_map = modes.shadow_map = modes.irradiance_cache =
              Mode::On;
        Timer t;
        Stats plan;
        plan_maps(scene, camera, opt, modes, plan);
        RenderResult r = render(scene, camera, opt);
        if (pass == 0) continue;  // warm-up round
        secs[forced] = t.seconds();
        err[forced] = relative_mse(r.film, ref);
        std::printf("   %-8s %.2f s, relMSE %.5f (caustic: %.2f s of shooting for %s photons)\n",
                    forced ? "all on" : "auto", secs[forced], err[forced],
                    r.stats.seconds("pm: photon shooting"), forced ? "0 stored" : "no");
      }
    std::printf("   auto saves %.2f s (%.0f%%), error ratio auto/on %.3f\n", secs[1] - secs[0],
                100 * (secs[1] - secs[0]) / secs[1], err[0] / err[1]);
  }
  return 0;
}
