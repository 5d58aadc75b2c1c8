// The glTF loader: the shipped scenes, transforms, materials, lights, cameras, textures, and
// every bad input in tests/data/bad.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "scenes/loader.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

std::string source_path(const std::string& rel) {
  return std::string(CAUSTIC_SOURCE_DIR) + "/" + rel;
}

struct Loaded {
  SceneData scene;
  std::string warnings;  // what the loader printed on stderr
};

Loaded load_capturing(const std::string& path) {
  testing::internal::CaptureStderr();
  try {
    SceneData scene = load_gltf(path);
    return {std::move(scene), testing::internal::GetCapturedStderr()};
  } catch (...) {
    testing::internal::GetCapturedStderr();
    throw;
  }
}

/// The SceneError message for `path`, checking that loading it fails quietly (no warnings).
std::string error_of(const std::string& path) {
  testing::internal::CaptureStderr();
  std::string message;
  try {
    load_gltf(path);
    ADD_FAILURE() << path << " loaded without error";
  } catch (const SceneError& e) {
    message = e.what();
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << "a failing load printed warnings";
  EXPECT_EQ(message.find('\n'), std::string::npos) << "the message is not one line: " << message;
  return message;
}

Vec3 geometric_normal(const SceneData& s, const Triangle& t) {
  Vec3 a = s.positions[t.v[0]], b = s.positions[t.v[1]], c = s.positions[t.v[2]];
  return normalize(cross(b - a, c - a));
}

Vec3 centroid(const SceneData& s, const Triangle& t) {
  return (s.positions[t.v[0]] + s.positions[t.v[1]] + s.positions[t.v[2]]) / 3.0f;
}

void expect_near(Vec3 a, Vec3 b, float tol, const std::string& what = "") {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

const Material& material_named(const SceneData& s, const std::string& name) {
  for (const Material& m : s.materials)
    if (m.name == name) return m;
  ADD_FAILURE() << "no material named " << name;
  return s.materials.front();
}

size_t triangles_with(const SceneData& s, const std::string& material) {
  return size_t(std::count_if(s.triangles.begin(), s.triangles.end(), [&](const Triangle& t) {
    return s.materials[t.material].name == material;
  }));
}

// ------------------------------------------------------------------------------------------
// A small glTF document built in the test, with one buffer (data URI, .bin or GLB chunk).

std::string base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t n = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 2]));
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

template <class T>
std::string raw_bytes(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

enum class Storage { DataUri, ExternalBin, Glb };

class MiniGltf {
 public:
  MiniGltf() {
    doc_ = {{"asset", {{"version", "2.0"}}},
            {"scene", 0},
            {"scenes", Json::array({Json{{"nodes", Json::array()}}})},
            {"nodes", Json::array()},
            {"meshes", Json::array()},
            {"accessors", Json::array()},
            {"bufferViews", Json::array()},
            {"cameras", Json::array({Json{{"type", "perspective"},
                                          {"perspective", {{"yfov", 0.8}, {"znear", 0.01}}}}})}};
  }
  Json& doc() { return doc_; }

  int view(const std::string& bytes, int stride = 0) {
    while (bin_.size() % 4) bin_.push_back('\0');
    Json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}};
    if (stride) v["byteStride"] = stride;
    bin_ += bytes;
    return push("bufferViews", v);
  }
  int accessor(int view, int component_type, const char* type, size_t count, size_t offset = 0,
               bool normalized = false) {
    Json a = {{"bufferView", view},
              {"componentType", component_type},
              {"type", type},
              {"count", count},
              {"byteOffset", offset}};
    if (normalized) a["normalized"] = true;
    return push("accessors", a);
  }
  int vec3s(const std::vector<float>& v) {
    return accessor(view(raw_bytes(v)), 5126, "VEC3", v.size() / 3);
  }
  int indices(const std::vector<uint16_t>& v) {
    return accessor(view(raw_bytes(v)), 5123, "SCALAR", v.size());
  }
  int mesh(Json primitives) { return push("meshes", {{"primitives", primitives}}); }
  /// A node; a root of the scene unless `root` is false.
  int node(Json n, bool root = true) {
    int index = push("nodes", n);
    if (root) doc_["scenes"][0]["nodes"].push_back(index);
    return index;
  }
  void camera_node() { node({{"name", "camera"}, {"camera", 0}, {"translation", {0, 0, 5}}}); }

  std::string write(const fs::path& dir, const std::string& name,
                    Storage storage = Storage::DataUri) const {
    Json doc = doc_;
    std::string bin = bin_;
    while (bin.size() % 4) bin.push_back('\0');
    Json buffer = {{"byteLength", bin.size()}};
    if (storage == Storage::DataUri)
      buffer["uri"] = "data:application/octet-stream;base64," + base64(bin);
    if (storage == Storage::ExternalBin) {
      buffer["uri"] = name + ".bin";
      std::ofstream(dir / (name + ".bin"), std::ios::binary) << bin;
    }
    if (!bin.empty()) doc["buffers"] = Json::array({buffer});
    fs::path path = dir / (name + (storage == Storage::Glb ? ".glb" : ".gltf"));
    std::ofstream out(path, std::ios::binary);
    if (storage != Storage::Glb) {
      out << doc.dump(1);
      return path.string();
    }
    std::string json = doc.dump();
    while (json.size() % 4) json.push_back(' ');
    auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    out.write("glTF", 4);
    u32(2);
    u32(uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    u32(uint32_t(json.size()));
    u32(0x4E4F534A);
    out << json;
    u32(uint32_t(bin.size()));
    u32(0x004E4942);
    out << bin;
    return path.string();
  }

 private:
  int push(const char* key, Json value) {
    doc_[key].push_back(std::move(value));
    return int(doc_[key].size() - 1);
  }
  Json doc_;
  std::string bin_;
};

/// One triangle (0,0,0), (1,0,0), (0,1,0), counter-clockwise seen from +z, normals +z.
Json triangle_primitive(MiniGltf& g, bool normals = true) {
  Json attributes = {{"POSITION", g.vec3s({0, 0, 0, 1, 0, 0, 0, 1, 0})}};
  if (normals) attributes["NORMAL"] = g.vec3s({0, 0, 1, 0, 0, 1, 0, 0, 1});
  return Json::array({Json{{"attributes", attributes}}});
}

class LoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "caustic-loader-XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// ------------------------------------------------------------------------------------------
// Shipped scenes

TEST(ShippedScenes, CornellBoxRoomSpheresLightAndCamera) {
  Loaded l = load_capturing(source_path("scenes/cornell-box/cornell-box.gltf"));
  const SceneData& s = l.scene;
  EXPECT_EQ(l.warnings, "");
  ASSERT_EQ(s.cameras.size(), 1u);
  const Camera& c = s.cameras[0];
  EXPECT_EQ(c.name, "camera");
  expect_near(c.position, {0, 1, 3.9f}, 1e-6f);
  expect_near(c.forward, {0, 0, -1}, 1e-6f);
  expect_near(c.right, {1, 0, 0}, 1e-6f);
  expect_near(c.up, {0, 1, 0}, 1e-6f);
  EXPECT_NEAR(c.yfov, 40 * kPi / 180, 1e-6);
  EXPECT_EQ(c.aspect, 1.0f);

  EXPECT_EQ(material_named(s, "white").kind, MaterialKind::Lambertian);
  EXPECT_EQ(material_named(s, "red").kind, MaterialKind::Lambertian);
  EXPECT_EQ(material_named(s, "green").kind, MaterialKind::Lambertian);
  const Material& glass = material_named(s, "glass");
  EXPECT_EQ(glass.kind, MaterialKind::Dielectric);
  EXPECT_FLOAT_EQ(glass.ior, 1.5f);
  expect_near(glass.base_color, Color(1.0f), 0);
  const Material& mirror = material_named(s, "mirror");
  EXPECT_EQ(mirror.kind, MaterialKind::Mirror);
  expect_near(mirror.base_color, Color(0.9f), 1e-6f);
  const Material& light = material_named(s, "light");
  expect_near(light.emission, {20, 16, 11}, 1e-5f);
  EXPECT_FALSE(material_named(s, "white").is_emissive());

  EXPECT_EQ(triangles_with(s, "light"), 2u);
  EXPECT_EQ(triangles_with(s, "white"), 6u);
  EXPECT_EQ(triangles_with(s, "red"), 2u);
  EXPECT_EQ(triangles_with(s, "green"), 2u);
  for (const char* sphere : {"glass", "mirror"}) {
    EXPECT_GE(triangles_with(s, sphere), 500u) << sphere;
    EXPECT_LE(triangles_with(s, sphere), 2000u) << sphere;
  }
  EXPECT_TRUE(s.lights.empty());
  EXPECT_TRUE(is_black(s.background));
  ASSERT_EQ(s.normals.size(), s.positions.size());
  ASSERT_EQ(s.uvs.size(), s.positions.size());

  // The spheres: smooth unit normals pointing away from their centre; resting on the floor,
  // inside the room, not touching each other.
  for (const char* sphere : {"glass", "mirror"}) {
    Bounds b;
    for (const Triangle& t : s.triangles)
      if (s.materials[t.material].name == sphere)
        for (uint32_t v : t.v) b.expand(s.positions[v]);
    EXPECT_NEAR(b.lo.y, 0.0f, 1e-5f) << sphere;
    EXPECT_GT(b.lo.x, -1.0f);
    EXPECT_LT(b.hi.x, 1.0f);
    EXPECT_GT(b.lo.z, -1.0f);
    EXPECT_LT(b.hi.z, 1.0f);
    EXPECT_LT(b.hi.y, 1.98f);
    for (const Triangle& t : s.triangles) {
      if (s.materials[t.material].name != sphere) continue;
      ASSERT_TRUE(t.has_normals);
      for (uint32_t v : t.v) {
        EXPECT_NEAR(length(s.normals[v]), 1.0f, 1e-5f);
        EXPECT_GT(dot(s.normals[v], s.positions[v] - b.center()), 0);
      }
      EXPECT_GT(dot(geometric_normal(s, t), centroid(s, t) - b.center()), 0) << "inward facet";
    }
  }
}

TEST(ShippedScenes, CornellDiffuseMatchesTheReferenceScene) {
  SceneData ours = load_capturing(source_path("scenes/cornell-diffuse/cornell-diffuse.gltf")).scene;
  SceneData ref =
      load_capturing(source_path("tests/data/refs/cornell-diffuse/cornell-diffuse.gltf")).scene;
  ASSERT_EQ(ours.positions.size(), ref.positions.size());
  ASSERT_EQ(ours.triangles.size(), ref.triangles.size());
  EXPECT_EQ(ours.triangles.size(), 32u);  // 5 room quads, 2 open boxes of 5 quads, the light
  for (size_t i = 0; i < ours.positions.size(); ++i) {
    expect_near(ours.positions[i], ref.positions[i], 1e-6f, "vertex " + std::to_string(i));
    expect_near(ours.normals[i], ref.normals[i], 1e-6f, "normal " + std::to_string(i));
  }
  for (size_t i = 0; i < ours.triangles.size(); ++i) {
    EXPECT_EQ(ours.triangles[i].v, ref.triangles[i].v);
    EXPECT_EQ(ours.triangles[i].material, ref.triangles[i].material);
  }
  ASSERT_EQ(ours.materials.size(), ref.materials.size());
  for (size_t i = 0; i < ours.materials.size(); ++i) {
    EXPECT_EQ(ours.materials[i].kind, ref.materials[i].kind);
    EXPECT_EQ(ours.materials[i].kind, MaterialKind::Lambertian);
    expect_near(ours.materials[i].base_color, ref.materials[i].base_color, 0);
    expect_near(ours.materials[i].emission, ref.materials[i].emission, 0);
  }
  // Ours adds a second camera, "floor" (light out of view, for the study presets), after the
  // reference's one: the default (first) camera is the reference's.
  ASSERT_EQ(ours.cameras.size(), 2u);
  EXPECT_EQ(ours.cameras[1].name, "floor");
  ASSERT_EQ(ref.cameras.size(), 1u);
  expect_near(ours.cameras[0].position, ref.cameras[0].position, 0);
  expect_near(ours.cameras[0].forward, ref.cameras[0].forward, 0);
  EXPECT_EQ(ours.cameras[0].yfov, ref.cameras[0].yfov);
  EXPECT_EQ(ours.cameras[0].name, "camera");
}

class Furnace : public ::testing::TestWithParam<float> {};

TEST_P(Furnace, ClosedInwardFacingEmissiveLambertianSphere) {
  float albedo = GetParam();
  char name[64];
  std::snprintf(name, sizeof(name), "furnace-%g", albedo);
  Loaded l = load_capturing(source_path(std::string("scenes/") + name + "/" + name + ".gltf"));
  const SceneData& s = l.scene;
  EXPECT_EQ(l.warnings, "");
  ASSERT_EQ(s.materials.size(), 1u);
  const Material& m = s.materials[0];
  EXPECT_EQ(m.kind, MaterialKind::Lambertian);
  expect_near(m.base_color, Color(albedo), 1e-7f);
  expect_near(m.emission, Color(1.0f), 0);
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_EQ(s.cameras[0].name, "camera");
  expect_near(s.cameras[0].position, Vec3(0.0f), 0);
  EXPECT_GE(s.triangles.size(), 1000u);
  EXPECT_LE(s.triangles.size(), 2000u);
  std::map<std::pair<uint32_t, uint32_t>, int> edges;  // directed edge -> uses
  for (const Triangle& t : s.triangles) {
    EXPECT_FALSE(t.has_normals);
    Vec3 to_centre = Vec3(0.0f) - centroid(s, t);
    EXPECT_GT(dot(geometric_normal(s, t), normalize(to_centre)), 0.9f) << "front face not inward";
    for (int k = 0; k < 3; ++k) ++edges[{t.v[k], t.v[(k + 1) % 3]}];
  }
  for (Vec3 p : s.positions) EXPECT_NEAR(length(p), 1.0f, 1e-6f);
  // Closed and consistently wound: every directed edge once, its reverse once.
  for (const auto& [edge, uses] : edges) {
    EXPECT_EQ(uses, 1);
    EXPECT_EQ(edges.count({edge.second, edge.first}), 1u) << "open edge";
  }
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, Furnace, ::testing::Values(0.5f, 0.95f));

TEST(ShippedScenes, GlossyPlatesEmittersAndPointLight) {
  Loaded l = load_capturing(source_path("scenes/glossy/glossy.gltf"));
  const SceneData& s = l.scene;
  EXPECT_EQ(l.warnings, "");
  std::vector<float> roughness;
  std::vector<const Material*> emitters;
  for (const Material& m : s.materials) {
    if (m.kind == MaterialKind::Glossy) {
      roughness.push_back(m.roughness);
      EXPECT_EQ(m.metallic, 1.0f);
    }
    if (m.is_emissive()) emitters.push_back(&m);
  }
  std::sort(roughness.begin(), roughness.end());
  ASSERT_EQ(roughness.size(), 4u);
  EXPECT_FLOAT_EQ(roughness[0], 0.05f);
  EXPECT_FLOAT_EQ(roughness[1], 0.15f);
  EXPECT_FLOAT_EQ(roughness[2], 0.35f);
  EXPECT_FLOAT_EQ(roughness[3], 0.7f);
  EXPECT_EQ(material_named(s, "floor").kind, MaterialKind::Lambertian);
  EXPECT_EQ(material_named(s, "wall").kind, MaterialKind::Lambertian);

  // Emitters of very different sizes (and so radiances), each covered by triangles.
  ASSERT_EQ(emitters.size(), 4u);
  float lo = kInf, hi = 0;
  for (const Material* m : emitters) {
    lo = std::min(lo, max_component(m->emission));
    hi = std::max(hi, max_component(m->emission));
    EXPECT_GT(triangles_with(s, m->name), 50u);
  }
  EXPECT_GT(hi / lo, 100.0f);

  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].kind, PunctualKind::Point);
  expect_near(s.lights[0].intensity, Color(5.0f), 1e-6f);
  expect_near(s.lights[0].position, {0, 3.5f, 3}, 1e-6f);

  ASSERT_EQ(s.cameras.size(), 1u);
  const Camera& c = s.cameras[0];
  EXPECT_EQ(c.name, "camera");
  expect_near(c.forward, normalize(Vec3(0, 0.7f, 0) - c.position), 1e-5f);
  EXPECT_NEAR(dot(c.right, c.up), 0, 1e-6);
  EXPECT_NEAR(c.right.y, 0, 1e-6);  // level camera
  // Every plate's centre is in view (inside the vertical and horizontal field of view).
  for (const Triangle& t : s.triangles) {
    if (s.materials[t.material].kind != MaterialKind::Glossy) continue;
    Vec3 d = centroid(s, t) - c.position;
    float z = dot(d, c.forward);
    ASSERT_GT(z, 0);
    EXPECT_LT(std::fabs(dot(d, c.up)) / z, std::tan(c.yfov / 2));
    EXPECT_LT(std::fabs(dot(d, c.right)) / z, std::tan(c.yfov / 2));
  }
}

// ------------------------------------------------------------------------------------------
// Transforms

/// Rotation matrix (row-major 3x3) of a unit quaternion, computed independently of core/.
std::array<double, 9> rotation(const double q[4]) {
  double x = q[0], y = q[1], z = q[2], w = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
}

TEST_F(LoaderTest, MatrixAndTrsGiveTheSameWorldPositions) {
  double n = std::sqrt(0.2 * 0.2 + 0.4 * 0.4 + 0.3 * 0.3 + 0.8 * 0.8);
  double q[4] = {0.2 / n, 0.4 / n, -0.3 / n, 0.8 / n};
  double t[3] = {1.5, -2, 0.25}, sc[3] = {2, 0.5, 3};
  std::array<double, 9> r = rotation(q);
  Json matrix = Json::array();  // column-major T * R * S
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row)
      matrix.push_back(col == 3 ? (row == 3 ? 1.0 : t[row])
                                : (row == 3 ? 0.0 : r[size_t(row * 3 + col)] * sc[col]));
  MiniGltf g;
  int mesh = g.mesh(triangle_primitive(g));
  g.node({{"mesh", mesh}, {"translation", t}, {"rotation", q}, {"scale", sc}});
  g.node({{"mesh", mesh}, {"matrix", matrix}});
  g.camera_node();
  SceneData s = load_capturing(g.write(dir_, "matrix-vs-trs", Storage::ExternalBin)).scene;
  ASSERT_EQ(s.positions.size(), 6u);
  const Vec3 local[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (int i = 0; i < 3; ++i) {
    Vec3 p = local[i];
    Vec3 expected;
    for (int row = 0; row < 3; ++row)
      expected[row] =
          float(r[size_t(row * 3)] * sc[0] * p.x + r[size_t(row * 3 + 1)] * sc[1] * p.y +
                r[size_t(row * 3 + 2)] * sc[2] * p.z + t[row]);
    expect_near(s.positions[size_t(i)], expected, 1e-5f, "TRS");
    expect_near(s.positions[size_t(i) + 3], expected, 1e-5f, "matrix");
  }
  // Shading normals follow the normal matrix, in both forms alike.
  for (int i = 0; i < 3; ++i) expect_near(s.normals[size_t(i)], s.normals[size_t(i) + 3], 1e-5f);
  EXPECT_GT(dot(s.normals[0], geometric_normal(s, s.triangles[0])), 0.99f);
}

TEST_F(LoaderTest, NodeHierarchyComposesParentTimesChild) {
  MiniGltf g;
  int mesh = g.mesh(triangle_primitive(g, false));
  float h = std::sqrt(0.5f);
  int child = g.node({{"mesh", mesh}, {"translation", {0, 2, 0}}, {"scale", {2, 2, 2}}}, false);
  int camera = g.node({{"name", "child camera"}, {"camera", 0}}, false);
  g.node({{"translation", {1, 0, 0}}, {"rotation", {0, 0, h, h}}, {"children", {child, camera}}});
  SceneData s = load_capturing(g.write(dir_, "hierarchy")).scene;
  ASSERT_EQ(s.positions.size(), 3u);
  // child: p -> 2p + (0,2,0); parent: 90 degrees about z, then + (1,0,0).
  expect_near(s.positions[0], {-1, 0, 0}, 1e-5f);
  expect_near(s.positions[1], {-1, 2, 0}, 1e-5f);
  expect_near(s.positions[2], {-3, 0, 0}, 1e-5f);
  ASSERT_EQ(s.cameras.size(), 1u);
  const Camera& c = s.cameras[0];
  EXPECT_EQ(c.name, "child camera");
  expect_near(c.position, {1, 0, 0}, 1e-6f);
  expect_near(c.right, {0, 1, 0}, 1e-6f);
  expect_near(c.up, {-1, 0, 0}, 1e-6f);
  expect_near(c.forward, {0, 0, -1}, 1e-6f);
}

TEST_F(LoaderTest, MirroringTransformsKeepTheGeometricNormalOnTheNormalSide) {
  MiniGltf g;
  int mesh = g.mesh(triangle_primitive(g));
  g.node({{"mesh", mesh}});
  g.node({{"mesh", mesh}, {"scale", {-1, 1, 1}}});
  g.node({{"mesh", mesh}, {"scale", {-1, -1, -1}}});
  g.node({{"mesh", mesh}, {"matrix", {1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}});
  g.camera_node();
  SceneData s = load_capturing(g.write(dir_, "mirror")).scene;
  ASSERT_EQ(s.triangles.size(), 4u);
  const Vec3 expected_normals[4] = {{0, 0, 1}, {0, 0, 1}, {0, 0, -1}, {0, 0, 1}};
  for (size_t i = 0; i < 4; ++i) {
    const Triangle& t = s.triangles[i];
    ASSERT_TRUE(t.has_normals);
    for (uint32_t v : t.v) expect_near(s.normals[v], expected_normals[i], 1e-6f);
    expect_near(geometric_normal(s, t), expected_normals[i], 1e-6f,
                "instance " + std::to_string(i) + ": winding not flipped back");
  }
  // The mirrored copy's vertices are mirrored, not reordered in the vertex array.
  expect_near(s.positions[4], {-1, 0, 0}, 0);
}

TEST_F(LoaderTest, NormalsUseTheInverseTransposeUnderNonUniformScale) {
  MiniGltf g;
  float k = std::sqrt(0.5f);
  Json prim = {{"attributes",
                {{"POSITION", g.vec3s({1, 0, 0, 0, 1, 0, 0, 1, 1})},
                 {"NORMAL", g.vec3s({k, k, 0, k, k, 0, k, k, 0})}}}};
  g.node({{"mesh", g.mesh(Json::array({prim}))}, {"scale", {2, 1, 1}}});
  g.camera_node();
  SceneData s = load_capturing(g.write(dir_, "scaled-normals")).scene;
  Vec3 expected = normalize(Vec3(0.5f, 1, 0));
  for (Vec3 n : s.normals) expect_near(n, expected, 1e-6f);
  expect_near(geometric_normal(s, s.triangles[0]), expected, 1e-6f);
}

TEST_F(LoaderTest, DefaultSceneIsTheSceneProperty) {
  MiniGltf g;
  int mesh = g.mesh(triangle_primitive(g));
  g.camera_node();
  int second = g.node({{"mesh", mesh}, {"translation", {0, 0, -7}}}, false);
  int cam = g.node({{"name", "other"}, {"camera", 0}}, false);
  g.doc()["scenes"].push_back({{"nodes", {second, cam}}});
  g.doc()["scene"] = 1;
  SceneData s = load_capturing(g.write(dir_, "two-scenes")).scene;
  ASSERT_EQ(s.triangles.size(), 1u);
  EXPECT_EQ(s.positions[0].z, -7.0f);
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_EQ(s.cameras[0].name, "other");
}

// ------------------------------------------------------------------------------------------
// Accessors

TEST_F(LoaderTest, InterleavedStrideByteIndicesNormalizedTexcoordsAndGlb) {
  struct Vertex {
    float p[3];
    uint16_t uv[2];
    uint32_t pad;
  };
  static_assert(sizeof(Vertex) == 20);
  std::vector<Vertex> vertices = {{{0, 0, 0}, {0, 0}, 0},
                                  {{1, 0, 0}, {65535, 0}, 0},
                                  {{0, 1, 0}, {0, 32768}, 0},
                                  {{1, 1, 0}, {65535, 65535}, 0}};
  for (Storage storage : {Storage::DataUri, Storage::Glb}) {
    MiniGltf g;
    int view = g.view(raw_bytes(vertices), 20);
    int pos = g.accessor(view, 5126, "VEC3", 4);
    int uv = g.accessor(view, 5123, "VEC2", 4, 12, true);
    std::vector<uint8_t> idx = {0, 1, 3, 0, 3, 2};
    int ind = g.accessor(g.view(raw_bytes(idx)), 5121, "SCALAR", 6);
    Json prims = Json::array(
        {Json{{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}, {"indices", ind}},
         Json{{"attributes", {{"POSITION", pos}}}, {"mode", 4}}});
    prims[1]["attributes"]["POSITION"] = g.vec3s({0, 0, 1, 1, 0, 1, 0, 1, 1});  // non-indexed
    g.node({{"mesh", g.mesh(prims)}});
    g.camera_node();
    SceneData s = load_capturing(g.write(dir_, "interleaved", storage)).scene;
    ASSERT_EQ(s.triangles.size(), 3u);
    expect_near(s.positions[3], {1, 1, 0}, 0);
    EXPECT_TRUE(s.triangles[0].has_uvs);
    EXPECT_FALSE(s.triangles[2].has_uvs);
    EXPECT_FLOAT_EQ(s.uvs[1].x, 1.0f);
    EXPECT_NEAR(s.uvs[2].y, 32768.0f / 65535.0f, 1e-7);
    EXPECT_EQ(s.triangles[1].v, (std::array<uint32_t, 3>{0, 3, 2}));
    expect_near(s.positions[s.triangles[2].v[1]], {1, 0, 1}, 0);
  }
}

TEST_F(LoaderTest, SparseAccessorsSubstituteElements) {
  MiniGltf g;
  int pos = g.vec3s({0, 0, 0, 1, 0, 0, 0, 1, 0});
  std::vector<uint16_t> which = {2};
  std::vector<float> values = {0, 5, 0};
  g.doc()["accessors"][pos]["sparse"] = {
      {"count", 1},
      {"indices", {{"bufferView", g.view(raw_bytes(which))}, {"componentType", 5123}}},
      {"values", {{"bufferView", g.view(raw_bytes(values))}}}};
  g.node({{"mesh", g.mesh(Json::array({Json{{"attributes", {{"POSITION", pos}}}}}))}});
  g.camera_node();
  SceneData s = load_capturing(g.write(dir_, "sparse")).scene;
  expect_near(s.positions[2], {0, 5, 0}, 0);
  expect_near(s.positions[1], {1, 0, 0}, 0);
}

TEST_F(LoaderTest, OtherModesAreSkippedWithAWarningNamingTheMesh) {
  MiniGltf g;
  Json prims = triangle_primitive(g);
  Json lines = prims[0];
  lines["mode"] = 1;
  prims.insert(prims.begin(), lines);
  g.node({{"mesh", g.mesh(prims)}});
  g.camera_node();
  Loaded l = load_capturing(g.write(dir_, "lines"));
  EXPECT_EQ(l.scene.triangles.size(), 1u);
  EXPECT_NE(l.warnings.find("caustic: warning: "), std::string::npos);
  EXPECT_NE(l.warnings.find("mesh 0 primitive 0"), std::string::npos) << l.warnings;
  EXPECT_NE(l.warnings.find("mode 1"), std::string::npos) << l.warnings;
}

TEST_F(LoaderTest, Texcoord1IsLoadedAndValidatedLikeTheOtherAttributes) {
  auto make = [&](const std::vector<float>& uv1, size_t count, const std::string& name) {
    MiniGltf g;
    Json prims = triangle_primitive(g);
    prims[0]["attributes"]["TEXCOORD_1"] = g.accessor(g.view(raw_bytes(uv1)), 5126, "VEC2", count);
    Json second = triangle_primitive(g);  // a primitive without TEXCOORD_1
    prims.push_back(second[0]);
    g.node({{"mesh", g.mesh(prims)}, {"name", "floor"}});
    g.camera_node();
    return g.write(dir_, name);
  };
  SceneData s = load_capturing(make({0.25f, 0.5f, 1, 0, 0, 1}, 3, "uv1")).scene;
  ASSERT_EQ(s.triangles.size(), 2u);
  ASSERT_EQ(s.uv1s.size(), s.positions.size());
  EXPECT_TRUE(s.triangles[0].has_uv1);
  EXPECT_FALSE(s.triangles[1].has_uv1);
  EXPECT_FLOAT_EQ(s.uv1s[s.triangles[0].v[0]].x, 0.25f);
  EXPECT_FLOAT_EQ(s.uv1s[s.triangles[0].v[2]].y, 1.0f);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].name, "floor");
  EXPECT_EQ(s.triangles[1].mesh, 0u);

  std::string count = error_of(make({0, 0, 1, 0}, 2, "uv1-count"));
  EXPECT_NE(count.find("mesh 0 primitive 0"), std::string::npos) << count;
  EXPECT_NE(count.find("TEXCOORD_1 has 2 elements but POSITION has 3"), std::string::npos) << count;
  std::string nan = error_of(make({0, 0, std::nanf(""), 0, 0, 1}, 3, "uv1-nan"));
  EXPECT_NE(nan.find("mesh 0 primitive 0"), std::string::npos) << nan;
  EXPECT_NE(nan.find("TEXCOORD_1 of vertex 1 is not finite"), std::string::npos) << nan;
}

TEST_F(LoaderTest, BadNormalsFallBackToGeometricNormalsWithAWarning) {
  MiniGltf g;
  float nan = std::nanf("");
  Json prim = {{"attributes",
                {{"POSITION", g.vec3s({0, 0, 0, 1, 0, 0, 0, 1, 0})},
                 {"NORMAL", g.vec3s({0, 0, 1, nan, 0, 1, 0, 0, 1})}}}};
  Json zero = {{"attributes",
                {{"POSITION", g.vec3s({0, 0, 0, 1, 0, 0, 0, 1, 0})},
                 {"NORMAL", g.vec3s({0, 0, 1, 0, 0, 0, 0, 0, 1})}}}};
  g.node({{"mesh", g.mesh(Json::array({prim, zero}))}});
  g.camera_node();
  Loaded l = load_capturing(g.write(dir_, "nan-normal"));
  ASSERT_EQ(l.scene.triangles.size(), 2u);
  EXPECT_FALSE(l.scene.triangles[0].has_normals);
  EXPECT_FALSE(l.scene.triangles[1].has_normals);
  EXPECT_NE(l.warnings.find("mesh 0 primitive 0: NORMAL of vertex 1"), std::string::npos)
      << l.warnings;
  EXPECT_NE(l.warnings.find("mesh 0 primitive 1: NORMAL of vertex 1"), std::string::npos)
      << l.warnings;
}

TEST_F(LoaderTest, AccessorChecksNameTheAccessorAndWhatIsWrong) {
  auto message = [&](auto edit) {
    MiniGltf g;
    g.node({{"mesh", g.mesh(triangle_primitive(g))}});
    g.camera_node();
    edit(g.doc());
    return error_of(g.write(dir_, "bad-accessor"));
  };
  std::string m = message([](Json& d) { d["accessors"][1]["componentType"] = 5123; });
  EXPECT_NE(m.find("mesh 0 primitive 0: NORMAL accessor 1: componentType"), std::string::npos) << m;
  m = message([](Json& d) { d["accessors"][0]["type"] = "VEC2"; });
  EXPECT_NE(m.find("POSITION accessor 0: type is VEC2"), std::string::npos) << m;
  m = message([](Json& d) { d["accessors"][0]["byteOffset"] = 4; });
  EXPECT_NE(m.find("> bufferView 0 byteLength 36"), std::string::npos) << m;
  m = message([](Json& d) { d["bufferViews"][0]["byteLength"] = 400; });
  EXPECT_NE(m.find("bufferView 0"), std::string::npos) << m;
  EXPECT_NE(m.find("buffer 0"), std::string::npos) << m;
  m = message([](Json& d) { d["bufferViews"][0]["byteStride"] = 6; });
  EXPECT_NE(m.find("bufferView 0: byteStride 6"), std::string::npos) << m;
  m = message([](Json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9; });
  EXPECT_NE(m.find("POSITION accessor 9: does not exist"), std::string::npos) << m;
  m = message([](Json& d) { d["nodes"][0]["mesh"] = 4; });
  EXPECT_NE(m.find("node 0: mesh 4 does not exist"), std::string::npos) << m;
  m = message([](Json& d) { d["nodes"][0]["children"] = {0}; });
  EXPECT_NE(m.find("node 0: is its own ancestor"), std::string::npos) << m;
}

// ------------------------------------------------------------------------------------------
// Materials, textures, background

TEST_F(LoaderTest, MaterialsFollowTheConventionsTable) {
  MiniGltf g;
  auto pbr = [](double metallic, double roughness) {
    return Json{{"metallicFactor", metallic}, {"roughnessFactor", roughness}};
  };
  g.doc()["materials"] = {
      {{"name", "untouched"}},
      {{"name", "glass"},
       {"pbrMetallicRoughness", pbr(0, 0)},
       {"extensions",
        {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
         {"KHR_materials_ior", {{"ior", 1.33}}}}}},
      {{"name", "mirror"}, {"pbrMetallicRoughness", pbr(1, 0)}},
      {{"name", "matte"}, {"pbrMetallicRoughness", pbr(0, 1)}},
      {{"name", "satin"}, {"pbrMetallicRoughness", pbr(0.5, 0.3)}},
      {{"name", "lamp"},
       {"pbrMetallicRoughness", pbr(0, 1)},
       {"emissiveFactor", {1, 0.5, 0.25}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4}}}}}},
      {{"name", "frosted"},
       {"pbrMetallicRoughness", pbr(0, 0.2)},
       {"extensions", {{"KHR_materials_transmission", {{"transmissionFactor", 0.5}}}}}},
  };
  // One triangle per material, each moved along x: coincident faces of different materials
  // would be dropped as ill-posed (CoincidentFacesOfAnotherMaterialAreDropped).
  for (int m = -1; m < 7; ++m) {
    Json p = triangle_primitive(g)[0];
    if (m >= 0) p["material"] = m;
    g.node({{"mesh", g.mesh(Json::array({p}))}, {"translation", {2.0 * (m + 1), 0, 0}}});
  }
  g.camera_node();
  Loaded l = load_capturing(g.write(dir_, "materials"));
  const SceneData& s = l.scene;
  ASSERT_EQ(s.materials.size(), 8u);
  EXPECT_EQ(s.materials[0].kind, MaterialKind::Glossy);  // glTF defaults: metallic = rough = 1
  EXPECT_EQ(s.materials[1].kind, MaterialKind::Dielectric);
  EXPECT_FLOAT_EQ(s.materials[1].ior, 1.33f);
  EXPECT_EQ(s.materials[2].kind, MaterialKind::Mirror);
  EXPECT_EQ(s.materials[3].kind, MaterialKind::Lambertian);
  EXPECT_EQ(s.materials[4].kind, MaterialKind::Glossy);
  EXPECT_FLOAT_EQ(s.materials[4].metallic, 0.5f);
  EXPECT_FLOAT_EQ(s.materials[4].roughness, 0.3f);
  expect_near(s.materials[5].emission, {4, 2, 1}, 1e-6f);
  EXPECT_EQ(s.materials[6].kind, MaterialKind::Glossy);
  EXPECT_NE(l.warnings.find("material 6 \"frosted\""), std::string::npos) << l.warnings;
  // The primitive without a material gets the appended default: Lambertian 0.8.
  const Material& fallback = s.materials[7];
  EXPECT_EQ(fallback.kind, MaterialKind::Lambertian);
  expect_near(fallback.base_color, Color(0.8f), 0);
  EXPECT_EQ(s.triangles[0].material, 7u);
  EXPECT_EQ(s.triangles[3].material, 2u);
}

// Two faces on the same three vertices with different materials: which one a ray meets
// would depend on its direction (the methods disagreed: path 0.202, light 0.159). The first in
// file order is kept, the other dropped with one warning; the same material twice is kept.
TEST_F(LoaderTest, CoincidentFacesOfAnotherMaterialAreDropped) {
  MiniGltf g;
  g.doc()["materials"] = Json::array({{{"name", "red"}}, {{"name", "blue"}}});
  Json red = triangle_primitive(g)[0];
  red["material"] = 0;
  Json blue = red;
  blue["material"] = 1;
  g.node({{"mesh", g.mesh(Json::array({red, blue, red}))}});
  g.camera_node();
  Loaded l = load_capturing(g.write(dir_, "coincident"));
  ASSERT_EQ(l.scene.triangles.size(), 2u);
  EXPECT_EQ(l.scene.triangles[0].material, 0u);
  EXPECT_EQ(l.scene.triangles[1].material, 0u);
  EXPECT_NE(l.warnings.find("1 triangle coincide"), std::string::npos) << l.warnings;
}

/// A 2x2 24-bit BMP: top row red, green; bottom row blue, grey 128.
std::string bmp_2x2() {
  std::string b = "BM";
  auto u32 = [&](uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { b.append(reinterpret_cast<const char*>(&v), 2); };
  u32(54 + 16), u32(0), u32(54);
  u32(40), u32(2), u32(2), u16(1), u16(24), u32(0), u32(16), u32(2835), u32(2835), u32(0), u32(0);
  const uint8_t rows[2][8] = {{255, 0, 0, 128, 128, 128, 0, 0},  // bottom row first, BGR
                              {0, 0, 255, 0, 255, 0, 0, 0}};
  for (const auto& row : rows) b.append(reinterpret_cast<const char*>(row), 8);
  return b;
}

TEST_F(LoaderTest, BaseColorTexturesAreDecodedAndLinearised) {
  MiniGltf g;
  g.doc()["images"] = {
      {{"name", "checker"}, {"uri", "data:image/bmp;base64," + base64(bmp_2x2())}}};
  g.doc()["textures"] = {{{"source", 0}}};
  g.doc()["materials"] = {
      {{"pbrMetallicRoughness",
        {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0}, {"roughnessFactor", 1}}}}};
  Json prim = triangle_primitive(g)[0];
  prim["material"] = 0;
  g.node({{"mesh", g.mesh(Json::array({prim}))}});
  g.camera_node();
  SceneData s = load_capturing(g.write(dir_, "texture")).scene;
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.materials[0].base_color_texture, 0);
  const Texture& t = s.textures[0];
  ASSERT_EQ(t.width, 2);
  ASSERT_EQ(t.height, 2);
  expect_near(t.texels[0], {1, 0, 0}, 1e-6f);  // row 0 is the top
  expect_near(t.texels[1], {0, 1, 0}, 1e-6f);
  expect_near(t.texels[2], {0, 0, 1}, 1e-6f);
  expect_near(t.texels[3], Color(0.2158605f), 1e-5f);  // sRGB 128 -> linear
}

TEST_F(LoaderTest, NormalTexturesAreLinearWithTheirScaleAndTransform) {
  // One image read as a base colour (sRGB) and as a normal map (linear): two scene textures;
  // the normal map keeps its scale and KHR_texture_transform, and loads without a warning.
  MiniGltf g;
  g.doc()["extensionsUsed"] = {"KHR_texture_transform"};
  g.doc()["images"] = {{{"uri", "data:image/bmp;base64," + base64(bmp_2x2())}}};
  g.doc()["textures"] = {{{"source", 0}}};
  const Json transform = {{"KHR_texture_transform", {{"scale", {2, 3}}}}};
  g.doc()["materials"] = {
      {{"pbrMetallicRoughness",
        {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0}, {"roughnessFactor", 1}}},
       {"normalTexture", {{"index", 0}, {"scale", 0.5}, {"extensions", transform}}}},
      {{"normalTexture", {{"index", 0}, {"texCoord", 1}}}}};
  for (int m = 0; m < 2; ++m) {  // one triangle each, side by side (coincident ones are dropped)
    Json p = triangle_primitive(g)[0];
    p["attributes"]["TEXCOORD_0"] =
        g.accessor(g.view(raw_bytes(std::vector<float>{0, 0, 1, 0, 0, 1})), 5126, "VEC2", 3);
    p["material"] = m;
    g.node({{"mesh", g.mesh(Json::array({p}))}, {"translation", {2.0 * m, 0, 0}}});
  }
  g.camera_node();
  Loaded l = load_capturing(g.write(dir_, "normal-map"));
  const SceneData& s = l.scene;
  ASSERT_EQ(s.textures.size(), 2u);
  const Material& m = s.materials[0];
  ASSERT_GE(m.normal_texture, 0);
  EXPECT_NE(m.normal_texture, m.base_color_texture);
  EXPECT_FLOAT_EQ(m.normal_scale, 0.5f);
  const Vec2 uv = m.normal_uv.point({0.25f, 0.5f});
  EXPECT_FLOAT_EQ(uv.x, 0.5f);
  EXPECT_FLOAT_EQ(uv.y, 1.5f);
  const Texture& t = s.textures[size_t(m.normal_texture)];
  expect_near(t.texels[3], Color(128 / 255.0f), 1e-6f);  // as stored, not linearised
  expect_near(s.textures[size_t(m.base_color_texture)].texels[3], Color(0.2158605f), 1e-5f);
  // A normal map on TEXCOORD_1 is the one warning, and the vertex normals stay.
  EXPECT_EQ(s.materials[1].normal_texture, -1);
  EXPECT_NE(l.warnings.find("material 1"), std::string::npos) << l.warnings;
  EXPECT_NE(l.warnings.find("normalTexture"), std::string::npos) << l.warnings;
  EXPECT_EQ(std::count(l.warnings.begin(), l.warnings.end(), '\n'), 1) << l.warnings;
}

TEST_F(LoaderTest, UndecodableTextureIsAnErrorNamingTheImage) {
  MiniGltf g;
  g.doc()["images"] = {{{"uri", "data:image/png;base64," + base64("definitely not a PNG")}}};
  g.doc()["textures"] = {{{"source", 0}}};
  g.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  Json prim = triangle_primitive(g)[0];
  prim["material"] = 0;
  g.node({{"mesh", g.mesh(Json::array({prim}))}});
  g.camera_node();
  std::string m = error_of(g.write(dir_, "bad-texture"));
  EXPECT_NE(m.find("bad-texture.gltf: image 0"), std::string::npos) << m;

  g.doc()["images"] = {{{"uri", "missing.png"}}};
  m = error_of(g.write(dir_, "missing-texture"));
  EXPECT_NE(m.find("image 0 \"missing.png\""), std::string::npos) << m;
}

TEST_F(LoaderTest, BackgroundComesFromSceneExtras) {
  MiniGltf g;
  g.node({{"mesh", g.mesh(triangle_primitive(g))}});
  g.camera_node();
  g.doc()["scenes"][0]["extras"] = {{"background", {0.1, 0.2, 0.3}}};
  SceneData s = load_capturing(g.write(dir_, "background")).scene;
  expect_near(s.background, {0.1f, 0.2f, 0.3f}, 1e-7f);
  g.doc()["scenes"][0]["extras"] = {{"background", {0.1, -0.2, 0.3}}};
  std::string m = error_of(g.write(dir_, "bad-background"));
  EXPECT_NE(m.find("scene 0: extras.background"), std::string::npos) << m;
}

// ------------------------------------------------------------------------------------------
// Cameras and lights

TEST_F(LoaderTest, CamerasDepthFirstNamedAndOrthographicSkipped) {
  MiniGltf g;
  g.node({{"mesh", g.mesh(triangle_primitive(g))}});
  g.doc()["cameras"].push_back(
      {{"type", "perspective"},
       {"perspective", {{"yfov", 0.5}, {"aspectRatio", 2.0}, {"znear", 1}}}});
  g.doc()["cameras"].push_back(
      {{"type", "orthographic"},
       {"orthographic", {{"xmag", 1}, {"ymag", 1}, {"znear", 0.1}, {"zfar", 10}}}});
  int inner = g.node({{"camera", 1}, {"translation", {0, 1, 0}}}, false);
  g.node({{"name", "outer"}, {"camera", 0}, {"children", {inner}}, {"translation", {0, 0, 3}}});
  g.node({{"name", "ortho"}, {"camera", 2}});
  Loaded l = load_capturing(g.write(dir_, "cameras"));
  const SceneData& s = l.scene;
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_EQ(s.cameras[0].name, "outer");
  EXPECT_EQ(s.cameras[0].aspect, 0.0f);
  EXPECT_FLOAT_EQ(s.cameras[0].yfov, 0.8f);
  EXPECT_EQ(s.cameras[1].name, "camera 1");
  EXPECT_FLOAT_EQ(s.cameras[1].aspect, 2.0f);
  expect_near(s.cameras[1].position, {0, 1, 3}, 0);
  EXPECT_NE(l.warnings.find("node 3 \"ortho\""), std::string::npos) << l.warnings;
  EXPECT_NE(l.warnings.find("orthographic"), std::string::npos) << l.warnings;
}

TEST_F(LoaderTest, PunctualLightsArePlacedByTheirNodes) {
  MiniGltf g;
  g.node({{"mesh", g.mesh(triangle_primitive(g))}});
  g.camera_node();
  float h = std::sqrt(0.5f);
  g.doc()["extensionsUsed"] = {"KHR_lights_punctual"};
  g.doc()["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"name", "bulb"}, {"type", "point"}, {"color", {1, 0.5, 0.25}}, {"intensity", 2}},
      {{"type", "spot"}, {"spot", Json::object()}},
      {{"name", "sun"}, {"type", "directional"}, {"intensity", 3}},
      {{"type", "spot"}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
  };
  auto light_node = [&](int light, Json fields) {
    fields["extensions"] = {{"KHR_lights_punctual", {{"light", light}}}};
    g.node(fields);
  };
  light_node(0, {{"translation", {1, 2, 3}}});
  light_node(1, {{"translation", {0, 4, 0}}, {"rotation", {-h, 0, 0, h}}});
  light_node(2, {{"rotation", {-h, 0, 0, h}}});
  light_node(3, Json::object());
  SceneData s = load_capturing(g.write(dir_, "lights")).scene;
  ASSERT_EQ(s.lights.size(), 4u);
  EXPECT_EQ(s.lights[0].name, "bulb");
  EXPECT_EQ(s.lights[0].kind, PunctualKind::Point);
  expect_near(s.lights[0].position, {1, 2, 3}, 0);
  expect_near(s.lights[0].intensity, {2, 1, 0.5f}, 1e-6f);
  EXPECT_EQ(s.lights[1].kind, PunctualKind::Spot);
  expect_near(s.lights[1].direction, {0, -1, 0}, 1e-6f);  // -Z turned 90 degrees about x
  EXPECT_FLOAT_EQ(s.lights[1].inner_cone, 0.0f);
  EXPECT_NEAR(s.lights[1].outer_cone, kPi / 4, 1e-6);
  expect_near(s.lights[1].intensity, Color(1.0f), 0);
  EXPECT_EQ(s.lights[2].kind, PunctualKind::Directional);
  expect_near(s.lights[2].direction, {0, -1, 0}, 1e-6f);
  expect_near(s.lights[2].intensity, Color(3.0f), 0);
  EXPECT_FLOAT_EQ(s.lights[3].inner_cone, 0.2f);
  EXPECT_FLOAT_EQ(s.lights[3].outer_cone, 0.5f);
  expect_near(s.lights[3].direction, {0, 0, -1}, 0);
}

// ------------------------------------------------------------------------------------------
// The bad inputs in tests/data/bad

std::string bad(const std::string& name) { return source_path("tests/data/bad/" + name); }

void expect_contains(const std::string& text, std::initializer_list<const char*> parts) {
  for (const char* part : parts) EXPECT_NE(text.find(part), std::string::npos) << text;
}

TEST(BadInputs, NotGltf) {
  expect_contains(error_of(bad("not-gltf.gltf")), {"not-gltf.gltf: ", "not a glTF 2.0 file: "});
}

TEST(BadInputs, MissingBin) {
  expect_contains(error_of(bad("missing-bin.gltf")),
                  {"missing-bin.gltf: buffer 0: ", "\"missing-bin.bin\" not found"});
}

TEST(BadInputs, AccessorOutOfRange) {
  expect_contains(error_of(bad("accessor-out-of-range.gltf")),
                  {"accessor-out-of-range.gltf: mesh 0 primitive 0: ", "POSITION accessor 0",
                   "count 30", "bufferView 0 byteLength 36"});
}

TEST(BadInputs, IndexOutOfRange) {
  expect_contains(error_of(bad("index-out-of-range.gltf")),
                  {"index-out-of-range.gltf: mesh 0 primitive 0: index 7 >= vertex count 3"});
}

TEST(BadInputs, NanPosition) {
  expect_contains(
      error_of(bad("nan-position.gltf")),
      {"nan-position.gltf: mesh 0 primitive 0: ", "POSITION of vertex 1", "not finite"});
}

TEST(BadInputs, InfPosition) {
  expect_contains(
      error_of(bad("inf-position.gltf")),
      {"inf-position.gltf: mesh 0 primitive 0: ", "POSITION of vertex 2", "not finite"});
}

TEST(BadInputs, NoCamera) {
  std::string path = bad("no-camera.gltf");
  EXPECT_EQ(error_of(path), path + ": no camera: the default scene has no perspective camera node");
}

TEST(BadInputs, RequiredExtension) {
  expect_contains(error_of(bad("required-extension.gltf")),
                  {"required-extension.gltf: extensionsRequired: ", "EXT_unknown_thing"});
}

TEST(BadInputs, ZeroAreaTriangleIsSkippedWithOneWarning) {
  Loaded l = load_capturing(bad("zero-area.gltf"));
  ASSERT_EQ(l.scene.triangles.size(), 1u);
  EXPECT_EQ(l.scene.triangles[0].v, (std::array<uint32_t, 3>{0, 1, 2}));
  expect_contains(l.warnings, {"caustic: warning: ", "zero-area.gltf: mesh 0 primitive 0",
                               "1 zero-area triangle of 2 skipped"});
  EXPECT_EQ(std::count(l.warnings.begin(), l.warnings.end(), '\n'), 1) << l.warnings;
}

TEST(BadInputs, ZeroPowerLightIsSkippedWithAWarning) {
  Loaded l = load_capturing(bad("zero-power-light.gltf"));
  EXPECT_TRUE(l.scene.lights.empty());
  EXPECT_EQ(l.scene.triangles.size(), 1u);
  expect_contains(l.warnings,
                  {"caustic: warning: ", "zero-power-light.gltf: light 0 \"dark\"", "zero power"});
  EXPECT_EQ(std::count(l.warnings.begin(), l.warnings.end(), '\n'), 1) << l.warnings;
}

TEST(BadInputs, MissingFileAndEmptyDirectoryNames) {
  expect_contains(error_of(source_path("tests/data/bad/no-such-file.gltf")),
                  {"no-such-file.gltf: file: not found"});
}

}  // namespace
}  // namespace caustic
