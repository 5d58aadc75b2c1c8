// Files written by other tools (scenes/foreign: Blender 3.4's glTF exporter, rewritten by
// glTF-Transform) load without a warning and render as they must: the floor under the file's
// point light has the radiance its light and checker texture give (KHR_lights_punctual units,
// sRGB texture decoding, KHR_texture_transform), a normal-mapped plane has the radiance its
// tilted normals give under the file's sun, every rewrite (.glb, data URIs, weld,
// KHR_mesh_quantization) renders as the original does, and the Draco rewrite, which Debian's
// tinygltf cannot decode, is one clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "render_util.h"
#include "scene_builder.h"

namespace caustic {
namespace {

std::string foreign(const std::string& name) {
  return std::string(CAUSTIC_SOURCE_DIR) + "/scenes/foreign/" + name;
}

TEST(ForeignScenes, BlenderExportLoadsWithEveryFeatureAndNoWarning) {
  test::TempDir dir("caustic-foreign");
  for (const char* name : {"blender.gltf", "blender.glb", "blender-embedded.gltf",
                           "blender-welded.glb", "blender-quantized.glb", "blender-normal.glb"}) {
    auto r = test::run_caustic(
        {"inspect", foreign(name), "--eye-rays", "256", "--pilot-photons", "256"}, dir.path());
    EXPECT_EQ(r.status, 0) << name << ": " << r.err;
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << name << ": " << r.err;
  }
  const SceneData s = load_gltf(foreign("blender.gltf"));
  ASSERT_EQ(s.materials.size() >= 4, true);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_FALSE(s.colors.empty()) << "the box's COLOR_0";
  bool transformed = false, mr = false, emissive_per_triangle = false;
  for (const Material& m : s.materials) {
    transformed |= m.base_color_texture >= 0 && m.base_color_uv.m[0] == 2.0f;
    mr |= m.metallic_roughness_texture >= 0 && m.kind == MaterialKind::Glossy;
    emissive_per_triangle |= m.source >= 0 && m.is_emissive();
  }
  EXPECT_TRUE(transformed) << "KHR_texture_transform scale 2 on the floor";
  EXPECT_TRUE(mr) << "the ball's metallicRoughnessTexture";
  EXPECT_TRUE(emissive_per_triangle) << "the panel's emissiveTexture";
}

TEST(ForeignScenes, FloorUnderTheLightHasTheRadianceItsLightAndTextureGive) {
  // Looking straight down from 1 m above the floor at two points: raycast gives
  // albedo / pi x I cos(theta) / r^2 there (I the file's intensity in W/sr, the light 2 m up).
  // The board is a 4 x 4 checker (sRGB 0.2 / 0.8 = linear 0.0331 / 0.6038) repeated twice by
  // KHR_texture_transform: the point under the light lies in a dark check, the point 0.5 m
  // along +x in a light one. Without the transform (1 m checks) both would be dark.
  const SceneData file = load_gltf(foreign("blender.gltf"));
  const PunctualLight light = file.lights[0];
  const float h = light.position.y;
  struct Probe {
    float dx;       // metres along +x from the point under the light
    double albedo;  // linear
  };
  for (const Probe& probe : {Probe{0, 0.0331}, Probe{0.5f, 0.6038}}) {
    SceneData data = file;
    const Vec3 floor = light.position + Vec3(probe.dx, -h, 0);
    data.cameras = {test::camera_at(floor + Vec3(0, 1, 0), floor, 0.05f)};
    Scene scene(std::move(data));
    RenderOptions o;
    o.method = Method::Raycast;
    o.spp = 16;
    const Film film = test::render_scene(scene, scene.data().cameras[0], 9, 9, o).film;
    const double r2 = double(h) * h + double(probe.dx) * probe.dx, cos = h / std::sqrt(r2);
    const double expected = probe.albedo * kInvPi * light.intensity.x * cos / r2;
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(test::block_mean(film, 3, 3, 3, 3, c), expected, 0.01 * expected)
          << "dx " << probe.dx << " channel " << c;
  }
}

TEST(ForeignScenes, BlenderNormalMapTiltsTheShadingAsItsSunSees) {
  // blender-normal.glb (make_blender_normal_map.py): a plane facing up, albedo 0.5, its normal
  // map tilting the left half of the view 30 degrees toward +u and the right half 30 degrees
  // toward +v (Blender's tangent space: G along its +v, glTF's -v), under a sun whose light
  // comes from L = (sin 30 cos 30, sin 30 sin 30, cos 30) in (u, v, up). Seen from the file's
  // camera straight above: albedo / pi x E x cos(ns, L), cos 0.9665 on the left, 0.875 on the
  // right. Without the map both would be 0.866; R flipped gives 0.533 on the left, G flipped
  // 0.625 on the right, R and G swapped the halves' values traded: each is caught. Tolerance
  // 1%: the map's 8-bit texels move the cosines by under 0.5%.
  const Scene scene(load_gltf(foreign("blender-normal.glb")));
  ASSERT_EQ(scene.data().lights.size(), 1u);
  const PunctualLight& sun = scene.data().lights[0];
  ASSERT_EQ(sun.kind, PunctualKind::Directional);
  ASSERT_EQ(scene.data().materials.size(), 1u);
  ASSERT_GE(scene.data().materials[0].normal_texture, 0);
  const double s = 0.5, c = std::sqrt(3.0) / 2, lambert = 0.5 * kInvPi * sun.intensity.x;
  const double left = s * s * c + c * c, right = s * s * s + c * c;
  for (Method method : {Method::Raycast, Method::Path}) {
    RenderOptions o;
    o.method = method;
    o.max_depth = 1;  // path: direct light only, through the four-lane hit records
    o.spp = 16;
    const Film film = test::render_scene(scene, scene.data().cameras[0], 32, 32, o).film;
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(test::block_mean(film, 3, 8, 10, 16, ch), left * lambert, 0.01 * left * lambert)
          << method_name(method) << " left half, channel " << ch;
      EXPECT_NEAR(test::block_mean(film, 19, 8, 10, 16, ch), right * lambert,
                  0.01 * right * lambert)
          << method_name(method) << " right half, channel " << ch;
    }
  }
}

TEST(ForeignScenes, EveryRewriteRendersAsTheOriginal) {
  RenderOptions o;
  o.method = Method::Raycast;
  o.spp = 4;
  auto picture = [&](const std::string& name) {
    const Scene scene(load_gltf(foreign(name)));
    return test::render_scene(scene, scene.data().cameras[0], 32, 32, o).film;
  };
  const Film original = picture("blender.gltf");
  EXPECT_GT(test::image_mean(original, 0), 1.0);
  for (const char* name :
       {"blender.glb", "blender-embedded.gltf", "blender-welded.glb", "blender-quantized.glb"}) {
    const Film f = picture(name);
    // 8 x 8 blocks: exact for the lossless rewrites; quantized positions (16 bits over the
    // scene's bounds) and normals (8-16 bits) move edges by well under a pixel.
    const bool lossy = std::string(name) == "blender-quantized.glb";
    for (int by = 0; by < 4; ++by)
      for (int bx = 0; bx < 4; ++bx)
        for (int c = 0; c < 3; ++c) {
          const double a = test::block_mean(original, bx * 8, by * 8, 8, 8, c),
                       b = test::block_mean(f, bx * 8, by * 8, 8, 8, c);
          EXPECT_NEAR(b, a, (lossy ? 0.02 : 1e-6) * std::max(a, 1.0))
              << name << " block " << bx << "," << by << " channel " << c;
        }
  }
}

TEST(ForeignScenes, DracoIsOneClearError) {
  test::TempDir dir("caustic-foreign");
  const std::string out = (dir.path() / "x.exr").string();
  auto r = test::run_caustic({"render", foreign("blender-draco.glb"), "-o", out}, dir.path());
  EXPECT_EQ(r.status, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("caustic: error: "), std::string::npos);
  EXPECT_NE(r.err.find("blender-draco.glb"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("KHR_draco_mesh_compression"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("without Draco"), std::string::npos) << r.err;
  EXPECT_FALSE(test::fs::exists(out));
}

TEST(ForeignScenes, UnsupportedOptionalExtensionIsOneWarningAndFallsBack) {
  // The diffuse Cornell box declaring an optional extension the renderer does not know, and a
  // required one it does not support.
  test::TempDir dir("caustic-foreign");
  const test::fs::path src = test::fs::path(CAUSTIC_SOURCE_DIR) / "scenes/cornell-diffuse";
  test::fs::copy_file(src / "cornell-diffuse.bin", dir.path() / "cornell-diffuse.bin");
  nlohmann::json doc = nlohmann::json::parse(test::slurp(src / "cornell-diffuse.gltf"));
  doc["extensionsUsed"] = {"KHR_materials_clearcoat"};
  std::ofstream(dir.path() / "optional.gltf") << doc.dump();
  doc["extensionsRequired"] = {"KHR_materials_clearcoat"};
  std::ofstream(dir.path() / "required.gltf") << doc.dump();
  const std::string out = (dir.path() / "x.exr").string();
  auto ok = test::run_caustic({"render", (dir.path() / "optional.gltf").string(), "-o", out,
                               "--width", "8", "--spp", "1", "-q"},
                              dir.path());
  EXPECT_EQ(ok.status, 0) << ok.err;
  ASSERT_EQ(ok.err_lines().size(), 1u) << ok.err;
  EXPECT_NE(ok.err.find("caustic: warning: "), std::string::npos) << ok.err;
  EXPECT_NE(ok.err.find("KHR_materials_clearcoat is not supported; the core metallic-roughness"),
            std::string::npos)
      << ok.err;
  auto bad = test::run_caustic(
      {"render", (dir.path() / "required.gltf").string(), "-o", (dir.path() / "y.exr").string()},
      dir.path());
  EXPECT_EQ(bad.status, 2);
  ASSERT_EQ(bad.err_lines().size(), 1u) << bad.err;
  EXPECT_NE(bad.err.find("KHR_materials_clearcoat is required by the file but not supported"),
            std::string::npos)
      << bad.err;
  EXPECT_FALSE(test::fs::exists(dir.path() / "y.exr"));
}

}  // namespace
}  // namespace caustic
