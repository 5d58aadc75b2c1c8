// libFuzzer harness for the glTF loader: any bytes either load into a scene that the renderer
// accepts (finite, in range) or fail with one SceneError line naming the file. Anything else
// (a crash, a sanitizer report, another exception, a multi-line message) is a finding.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/scene.h"
#include "scenes/loader.h"

namespace {

/// One file per process (libFuzzer runs inputs one after another in a process), in a folder
/// of its own so that a buffer's relative URI resolves to nothing we ship.
const std::string& scratch_path() {
  static const std::string path = [] {
    std::string dir =
        (std::filesystem::temp_directory_path() / "caustic-fuzz-loader-XXXXXX").string();
    if (!mkdtemp(dir.data())) std::abort();
    return dir + "/input.gltf";
  }();
  return path;
}

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_loader: %s\n", what);
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = scratch_path();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    caustic::SceneData scene = caustic::load_gltf(path);
    for (const auto& p : scene.positions)
      check(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z), "non-finite vertex");
    for (const auto& c : scene.cameras) check(std::isfinite(c.yfov) && c.yfov > 0, "bad camera");
    std::vector<caustic::Camera> cameras = scene.cameras;
    caustic::Scene built(std::move(scene));  // the BVH and light set accept what loaded
    for (const auto& c : cameras) (void)built.intersect({c.position, c.forward});  // Embree too
  } catch (const caustic::SceneError& e) {
    const std::string m = e.what();
    check(m.find('\n') == std::string::npos, "a SceneError of more than one line");
    check(m.rfind(path, 0) == 0, "a SceneError that does not start with the file's name");
  }
  return 0;
}
