// Helpers for render tests: load a shipped scene, render it with the library's own entry
// point (the one `caustic render` uses), and reduce images to statistics.
#pragma once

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

}  // namespace caustic::test
