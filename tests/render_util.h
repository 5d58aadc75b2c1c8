// Helpers for render tests: load a shipped scene, render it with the library's own entry
// point (the one `caustic render` uses), and reduce images to statistics.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "passes/pass.h"
#include "scenes/loader.h"

namespace caustic::test {

inline std::string scene_path(const std::string& name) {
  return std::string(CAUSTIC_SOURCE_DIR) + "/scenes/" + name + "/" + name + ".gltf";
}

struct Rendered {
  Film film;
  Image image;
  RenderResult result;
};

inline RenderResult render_scene(const Scene& scene, const Camera& cam, int w, int h,
                                 RenderOptions opt) {
  opt.quiet = true;
  PerspectiveCamera camera(cam, w, h);
  return render(scene, camera, opt);
}

/// `data` lit also by a point, a spot and a directional light, with an environment of
/// (0.2, 0.3, 0.4) seen through any opening: every kind of light a test of a light-sampling
/// method should meet.
inline SceneData with_punctual_lights(SceneData lit) {
  lit.lights.push_back(
      {"point", PunctualKind::Point, {0.2f, 1.2f, 0.3f}, {0, 0, -1}, Color(2.0f), 0, kPi / 4});
  lit.lights.push_back(
      {"spot", PunctualKind::Spot, {-0.3f, 1.5f, 0.2f}, {0, -1, 0}, Color(3.0f), 0.3f, 0.6f});
  lit.lights.push_back({"sun",
                        PunctualKind::Directional,
                        {},
                        normalize(Vec3(0.3f, -1, -0.2f)),
                        Color(0.5f),
                        0,
                        kPi / 4});
  lit.background = Color(0.2f, 0.3f, 0.4f);
  return lit;
}

/// A shipped scene (scene_path) loaded, with its first camera.
struct Loaded {
  Camera cam;
  std::unique_ptr<Scene> scene;
};
inline Loaded load(const std::string& name) {
  SceneData data = load_gltf(scene_path(name));
  Camera cam = data.cameras.front();
  return {cam, std::make_unique<Scene>(std::move(data))};
}

/// Mean of channel c over a block of pixels.
inline double block_mean(const Film& film, int x0, int y0, int bw, int bh, int c) {
  double s = 0;
  for (int y = y0; y < y0 + bh; ++y)
    for (int x = x0; x < x0 + bw; ++x) s += film.value(x, y)[c];
  return s / (bw * bh);
}

inline double image_mean(const Film& film, int c) {
  return block_mean(film, 0, 0, film.width(), film.height(), c);
}

/// Mean over the pixels and the three channels.
inline double film_mean(const Film& film) {
  double s = 0;
  for (int c = 0; c < 3; ++c) s += image_mean(film, c) / 3;
  return s;
}

/// A render's statistic `key` (its "value" in the JSON stats), or -1 when it has none.
inline double stat(const RenderResult& r, const std::string& key) {
  auto j = r.stats.to_json();
  return j.contains(key) ? j[key]["value"].get<double>() : -1.0;
}

}  // namespace caustic::test
