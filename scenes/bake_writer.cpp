// The baked-scene writer (see scenes/bake_writer.h and docs/lightmaps.md). The output is built
// afresh as JSON: the source's JSON gives the materials, textures, images, samplers, cameras
// and lights to copy (only those still used, renumbered), tinygltf the bytes of images stored
// in the source's buffers; the geometry comes from the loaded SceneData.
#include "scenes/bake_writer.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <tuple>

#include "core/stats.h"

namespace caustic {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int kFloat = 5126, kArrayBuffer = 34962;

/// Extensions that describe how the source stored its geometry: the output's geometry is plain
/// float, so they no longer apply.
bool geometry_extension(const std::string& name) {
  return name == "KHR_mesh_quantization" || name == "KHR_draco_mesh_compression" ||
         name == "EXT_meshopt_compression";
}

// ---- reading the source

/// Images are neither decoded nor re-encoded: only the bytes of buffer-held ones are needed.
bool skip_image_load(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;
}

struct Source {
  Json doc;               // the source's JSON
  tinygltf::Model model;  // its buffers' bytes
};

Source read_source(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be opened");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const bool glb = bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  Source s;
  uint32_t json_length = 0;
  if (glb) std::memcpy(&json_length, bytes.data() + 12, 4);
  if (glb && 20 + size_t(json_length) > bytes.size())
    throw std::runtime_error(path + ": the GLB JSON chunk is truncated");
  s.doc = glb ? Json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_length, nullptr, false)
              : Json::parse(bytes, nullptr, false);
  if (s.doc.is_discarded() || !s.doc.is_object())
    throw std::runtime_error(path + ": cannot be re-read for baking: invalid JSON");
  tinygltf::TinyGLTF parser;
  parser.SetImageLoader(skip_image_load, nullptr);
  std::string err, warn;
  const std::string dir = fs::path(path).parent_path().string();
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const bool ok =
      glb ? parser.LoadBinaryFromMemory(&s.model, &err, &warn, data, unsigned(bytes.size()), dir)
          : parser.LoadASCIIFromString(&s.model, &err, &warn, bytes.data(), unsigned(bytes.size()),
                                       dir);
  if (!ok) throw std::runtime_error(path + ": cannot be re-read for baking: " + err);
  return s;
}

const Json& array_of(const Json& object, const char* key) {
  static const Json empty = Json::array();
  auto it = object.find(key);
  return it != object.end() && it->is_array() ? *it : empty;
}

std::string base64(const unsigned char* data, size_t size) {
  static const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t n = uint32_t(data[i]) << 16 | (i + 1 < size ? uint32_t(data[i + 1]) << 8 : 0) |
                       (i + 2 < size ? uint32_t(data[i + 2]) : 0);
    out += kDigits[n >> 18 & 63];
    out += kDigits[n >> 12 & 63];
    out += i + 1 < size ? kDigits[n >> 6 & 63] : '=';
    out += i + 2 < size ? kDigits[n & 63] : '=';
  }
  return out;
}

// ---- placement: world frames as translation + rotation

/// Unit quaternion (x, y, z, w) of the rotation whose columns are x, y, z (orthonormal,
/// right-handed).
std::array<double, 4> quaternion(Vec3 x, Vec3 y, Vec3 z) {
  const double m00 = x.x, m11 = y.y, m22 = z.z, trace = m00 + m11 + m22;
  std::array<double, 4> q;
  if (trace > 0) {
    const double s = 0.5 / std::sqrt(trace + 1);
    q = {(y.z - z.y) * s, (z.x - x.z) * s, (x.y - y.x) * s, 0.25 / s};
  } else if (m00 > m11 && m00 > m22) {
    const double s = 2 * std::sqrt(1 + m00 - m11 - m22);
    q = {0.25 * s, (y.x + x.y) / s, (z.x + x.z) / s, (y.z - z.y) / s};
  } else if (m11 > m22) {
    const double s = 2 * std::sqrt(1 + m11 - m00 - m22);
    q = {(y.x + x.y) / s, 0.25 * s, (z.y + y.z) / s, (z.x - x.z) / s};
  } else {
    const double s = 2 * std::sqrt(1 + m22 - m00 - m11);
    q = {(z.x + x.z) / s, (z.y + y.z) / s, 0.25 * s, (x.y - y.x) / s};
  }
  const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= len;
  return q;
}

/// A node placed at `position` with local -Z along `forward` (and +Y along `up` when given).
/// A node at world position `position` (double: a scene far from the origin keeps its
/// millimetres), its -z along `forward` and its y toward `up`.
Json placed_node(const std::string& name, Vec3d position, Vec3 forward, Vec3 up) {
  const Vec3 z = -normalize(forward);
  Vec3 y = up - dot(up, z) * z;
  if (!(length(y) > 1e-6f)) y = std::fabs(z.y) < 0.9f ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
  y = normalize(y - dot(y, z) * z);
  const Vec3 x = cross(y, z);
  Json node = {{"translation", {position.x, position.y, position.z}}};
  const auto q = quaternion(x, y, z);
  if (std::fabs(q[3]) < 1 - 1e-12) node["rotation"] = q;
  if (!name.empty()) node["name"] = name;
  return node;
}

// ---- the output

class BakedScene {
 public:
  BakedScene(Source& source, std::string source_path, const SceneData& scene,
             const BakeOutput& bake)
      : src_(source), source_path_(std::move(source_path)), scene_(scene), bake_(bake) {}

  Json build() {
    const Json& asset = src_.doc.value("asset", Json::object());
    out_["asset"] = {{"version", "2.0"}, {"generator", bake_.generator}};
    if (asset.contains("copyright")) out_["asset"]["copyright"] = asset["copyright"];
    lightmap_sampler_ =
        add_sampler({{"magFilter", 9729}, {"minFilter", 9729}, {"wrapS", 33071}, {"wrapT", 33071}});
    add_cameras();
    add_lights();
    add_meshes();
    finish();
    return out_;
  }

 private:
  // -- buffers and accessors
  int add_accessor(const std::vector<float>& values, const char* type, int components,
                   bool bounds) {
    while (bin_.size() % 4) bin_.push_back(0);
    Json view = {{"buffer", 0},
                 {"byteOffset", bin_.size()},
                 {"byteLength", values.size() * sizeof(float)},
                 {"target", kArrayBuffer}};
    const auto* bytes = reinterpret_cast<const unsigned char*>(values.data());
    bin_.insert(bin_.end(), bytes, bytes + values.size() * sizeof(float));
    push("bufferViews", view);
    Json a = {{"bufferView", out_["bufferViews"].size() - 1},
              {"componentType", kFloat},
              {"count", values.size() / size_t(components)},
              {"type", type}};
    if (bounds) {
      std::vector<double> lo(size_t(components), 1e300), hi(size_t(components), -1e300);
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % size_t(components)] = std::min(lo[i % size_t(components)], double(values[i]));
        hi[i % size_t(components)] = std::max(hi[i % size_t(components)], double(values[i]));
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    return push("accessors", a);
  }

  int push(const char* array, Json value) {
    out_[array].push_back(std::move(value));
    return int(out_[array].size() - 1);
  }

  int add_sampler(Json sampler) { return push("samplers", std::move(sampler)); }

  // -- cameras and lights, on root nodes of their own at their world placement
  void add_cameras() {
    const Json& cameras = array_of(src_.doc, "cameras");
    for (const Camera& c : scene_.cameras) {
      Json cam = c.gltf_camera >= 0 && size_t(c.gltf_camera) < cameras.size()
                     ? cameras[size_t(c.gltf_camera)]
                     : Json{{"type", "perspective"}, {"perspective", {{"yfov", c.yfov}}}};
      Json& p = cam["perspective"];
      if (!p.contains("znear") || !(p["znear"].get<double>() > 0)) p["znear"] = 0.01;
      // An infinite projection omits zfar (zfar = 0 is invalid glTF).
      if (p.contains("zfar") &&
          !(p["zfar"].is_number() && p["zfar"].get<double>() > p["znear"].get<double>()))
        p.erase("zfar");
      Json node = placed_node(c.name, world(c.position), c.forward, c.up);
      node["camera"] = push("cameras", cam);
      root(node);
    }
  }

  /// The glTF light of `l`: the source's own, or, for a light the source held as metadata (an
  /// earlier bake's), one made from what was loaded.
  static Json light_json(const PunctualLight& l, const Json* lights) {
    if (lights && l.gltf_light >= 0 && size_t(l.gltf_light) < lights->size())
      return (*lights)[size_t(l.gltf_light)];
    const float peak = max_component(l.intensity);
    Json j = {{"type", l.kind == PunctualKind::Spot          ? "spot"
                       : l.kind == PunctualKind::Directional ? "directional"
                                                             : "point"},
              {"intensity", peak},
              {"color", {l.intensity.x / peak, l.intensity.y / peak, l.intensity.z / peak}}};
    if (!l.name.empty()) j["name"] = l.name;
    if (l.kind == PunctualKind::Spot)
      j["spot"] = {{"innerConeAngle", l.inner_cone}, {"outerConeAngle", l.outer_cone}};
    return j;
  }

  void add_lights() {
    const Json* lights = nullptr;
    if (auto e = src_.doc.find("extensions"); e != src_.doc.end() && e->is_object())
      if (auto k = e->find("KHR_lights_punctual"); k != e->end() && k->is_object())
        lights = &array_of(*k, "lights");
    for (const PunctualLight& l : scene_.lights) {
      Json node = placed_node(l.name, world(l.position), l.direction, Vec3(0, 1, 0));
      if (bake_.mode == BakeMode::Lightmap) {
        // Its light, direct and shadowed, is in the lightmaps: an engine that also lit the
        // lightmapped materials with it would count it twice (and without the baked shadows).
        // It stays as metadata, which Caustic's loader reads back as a light.
        node["light"] = light_json(l, lights);
        baked_lights_.push_back(std::move(node));
        continue;
      }
      Json& ext = out_["extensions"]["KHR_lights_punctual"]["lights"];
      ext.push_back(light_json(l, lights));
      node["extensions"]["KHR_lights_punctual"] = {{"light", ext.size() - 1}};
      root(node);
    }
  }

  /// World coordinates of a render-space point.
  Vec3d world(Vec3 p) const {
    return {scene_.origin.x + double(p.x), scene_.origin.y + double(p.y),
            scene_.origin.z + double(p.z)};
  }

  void root(Json node) { out_["scenes"][0]["nodes"].push_back(push("nodes", std::move(node))); }

  // -- materials
  /// The glTF material a scene material stands for (the loader's per-triangle copies of
  /// emissive-textured materials name their source).
  uint32_t glTF_material(uint32_t m) const {
    return m < scene_.materials.size() && scene_.materials[m].source >= 0
               ? uint32_t(scene_.materials[m].source)
               : m;
  }

  /// The source's material `m` (or the loader's default), as JSON.
  Json source_material(uint32_t m) const {
    const Json& materials = array_of(src_.doc, "materials");
    if (m < materials.size()) return materials[m];
    return {
        {"name", "default"},
        {"pbrMetallicRoughness",
         {{"baseColorFactor", {0.8, 0.8, 0.8, 1}}, {"metallicFactor", 0}, {"roughnessFactor", 1}}}};
  }

  Json lightmap_info(size_t mesh, int texture) const {
    const BakedLightmap& lm = bake_.meshes[mesh];
    Json info = {
        {"texture", texture},
        {"texCoord", bake_.mode == BakeMode::Unlit ? 0 : 1},
        {"hdr", lm.exr},
        {"hdr_quantity",
         "R G B: irradiance W m^-2 on the front (counter-clockwise) side; also indirect.*, "
         "back.*, back_indirect.*, area (m^2) and valid"}};
    if (bake_.mode == BakeMode::Lightmap) {
      info["quantity"] = "irradiance / pi (radiance leaving a white Lambertian surface)";
      info["unit"] = "W m^-2 sr^-1";
      info["encoding"] = "linear = scale * srgb_to_linear(texel)";
      info["scale"] = lm.scale;
    } else {
      info["quantity"] = "lit radiance: emission + albedo x irradiance / pi, clamped to 1";
      info["unit"] = "W m^-2 sr^-1";
      info["encoding"] = "linear = srgb_to_linear(texel)";
    }
    if (!lm.exr_back.empty()) info["hdr_back"] = lm.exr_back;
    return info;
  }

  /// The output material of source material `m` on mesh instance `mesh` (`lit`: the primitive
  /// reads the mesh's lightmap texture `texture`).
  int material(uint32_t m, size_t mesh, bool lit, int texture) {
    const auto key = std::make_tuple(m, lit ? long(mesh) : -1L);
    if (auto it = materials_.find(key); it != materials_.end()) return it->second;
    Json mat = source_material(m);
    if (!lit || bake_.mode == BakeMode::Lightmap) remap_textures(mat);
    if (lit && bake_.mode == BakeMode::Lightmap) {
      mat["extensions"]["MOZ_lightmap"] = {
          {"index", texture}, {"texCoord", 1}, {"intensity", kPi * bake_.meshes[mesh].scale}};
    } else if (lit) {
      Json unlit = {{"pbrMetallicRoughness",
                     {{"baseColorTexture", {{"index", texture}}},
                      {"metallicFactor", 0},
                      {"roughnessFactor", 1}}},
                    {"extensions", {{"KHR_materials_unlit", Json::object()}}}};
      if (mat.contains("name")) unlit["name"] = mat["name"];
      if (mat.contains("doubleSided")) unlit["doubleSided"] = mat["doubleSided"];
      mat = unlit;
    }
    if (lit) {
      const std::string name = mat.value("name", "material " + std::to_string(m));
      mat["name"] = name + " (" + scene_.meshes[mesh].name + " lightmap)";
      mat["extras"]["caustic_lightmap"] = lightmap_info(mesh, texture);
      mat["extras"]["caustic_lightmap"].erase("texture");
    }
    return materials_[key] = push("materials", std::move(mat));
  }

  // -- meshes: one world-space mesh per instance, one root node each
  struct Group {
    uint32_t material;
    bool normals, uv0, lit, colors;
    auto key() const { return std::make_tuple(material, normals, uv0, lit, colors); }
  };

  void add_meshes() {
    const size_t count = bake_.meshes.size();
    std::vector<std::vector<uint32_t>> by_mesh(count);
    for (size_t i = 0; i < scene_.triangles.size(); ++i)
      by_mesh[std::min<size_t>(scene_.triangles[i].mesh, count - 1)].push_back(uint32_t(i));
    for (size_t m = 0; m < count; ++m)
      if (!by_mesh[m].empty()) add_mesh(m, by_mesh[m]);
  }

  int lightmap_texture(size_t m) {
    const BakedLightmap& lm = bake_.meshes[m];
    const std::string name = scene_.meshes.size() > m ? scene_.meshes[m].name : "mesh";
    const int image =
        push("images", {{"uri", lm.png}, {"mimeType", "image/png"}, {"name", name + " lightmap"}});
    return push("textures",
                {{"source", image}, {"sampler", lightmap_sampler_}, {"name", name + " lightmap"}});
  }

  void add_mesh(size_t m, const std::vector<uint32_t>& tris) {
    const bool has_map = !bake_.meshes[m].png.empty();  // not all mirror or glass
    const int texture = has_map ? lightmap_texture(m) : -1;
    std::map<std::tuple<uint32_t, bool, bool, bool, bool>, std::vector<uint32_t>> groups;
    std::vector<Group> order;
    for (uint32_t ti : tris) {
      const Triangle& t = scene_.triangles[ti];
      // Ideal specular materials store no photons and have no texels.
      const Group g{glTF_material(t.material), t.has_normals, t.has_uvs,
                    has_map && !scene_.materials[t.material].is_specular(),
                    t.has_colors && !scene_.colors.empty()};
      auto [it, fresh] = groups.try_emplace(g.key());
      if (fresh) order.push_back(g);
      it->second.push_back(ti);
    }
    const std::string name = scene_.meshes.size() > m ? scene_.meshes[m].name : "mesh";
    Json mesh = {{"name", name}, {"primitives", Json::array()}};
    for (const Group& g : order)
      mesh["primitives"].push_back(primitive(g, groups[g.key()], m, texture));
    Json node = {{"name", name}, {"mesh", push("meshes", mesh)}};
    // The loader's render space (positions relative to SceneData::origin) back to the world.
    const Vec3d o = scene_.origin;
    if (o.x != 0 || o.y != 0 || o.z != 0) node["translation"] = {o.x, o.y, o.z};
    if (has_map) {
      Json info = lightmap_info(m, texture);
      node["extras"]["caustic_lightmap"] = info;
    }
    root(node);
  }

  struct Attributes {
    std::vector<float> pos, nrm, uv0, uv1, rgb;
  };

  /// Vertex k of scene triangle ti, appended to the primitive's attributes.
  void append_vertex(const Group& g, uint32_t ti, int k, Attributes& a) const {
    const Triangle& t = scene_.triangles[ti];
    const Vec3 p = scene_.positions[t.v[k]];
    a.pos.insert(a.pos.end(), {p.x, p.y, p.z});
    if (g.normals) {
      const Vec3 n = normalize(scene_.normals[t.v[k]]);
      a.nrm.insert(a.nrm.end(), {n.x, n.y, n.z});
    }
    if (g.colors) {
      const Color c = scene_.colors[t.v[k]];
      a.rgb.insert(a.rgb.end(), {c.x, c.y, c.z});
    }
    const Vec2 lm = bake_.tri_uv1[ti][size_t(k)];
    // Unlit: the lit texture is the material's only one and reads TEXCOORD_0, the set every
    // viewer reads. Lightmap: TEXCOORD_1, and glTF wants TEXCOORD_0 before it: without
    // coordinates of its own, a lit primitive repeats its lightmap coordinates there.
    const bool unlit = g.lit && bake_.mode == BakeMode::Unlit;
    if (unlit || (g.lit && !g.uv0))
      a.uv0.insert(a.uv0.end(), {lm.x, lm.y});
    else if (g.uv0)
      a.uv0.insert(a.uv0.end(), {scene_.uvs[t.v[k]].x, scene_.uvs[t.v[k]].y});
    if (g.lit && !unlit) a.uv1.insert(a.uv1.end(), {lm.x, lm.y});
  }

  /// The glTF TANGENT of a vertex of triangle ti whose normal is n: the tangent space Caustic
  /// renders normal maps in (Scene::normal_mapped): the triangle's direction of increasing
  /// TEXCOORD_0 u made orthogonal to n, w = 1 when cross(n, tangent) points to the image's up
  /// (decreasing v), else -1. Written so that engines need not generate their own.
  std::array<float, 4> tangent(uint32_t ti, Vec3 n) const {
    const Triangle& t = scene_.triangles[ti];
    const Vec3 p0 = scene_.positions[t.v[0]];
    const Vec3 e1 = scene_.positions[t.v[1]] - p0, e2 = scene_.positions[t.v[2]] - p0;
    const Vec2 a = scene_.uvs[t.v[0]], b = scene_.uvs[t.v[1]], c = scene_.uvs[t.v[2]];
    const Vec2 d1{b.x - a.x, b.y - a.y}, d2{c.x - a.x, c.y - a.y};
    const float det = d1.x * d2.y - d1.y * d2.x;
    Vec3 dpdu = std::fabs(det) > 1e-20f ? (e1 * d2.y - e2 * d1.y) / det : e1;
    Vec3 dpdv = std::fabs(det) > 1e-20f ? (e2 * d1.x - e1 * d2.x) / det : e2;
    Vec3 tan = dpdu - n * dot(n, dpdu);
    if (!(length(tan) > 0) || !std::isfinite(length(tan))) {  // any direction in the plane
      tan = std::fabs(n.x) < 0.9f ? cross(n, Vec3(1, 0, 0)) : cross(n, Vec3(0, 1, 0));
      dpdv = -cross(n, tan);
    }
    tan = normalize(tan);
    return {tan.x, tan.y, tan.z, dot(cross(n, tan), -dpdv) >= 0 ? 1.0f : -1.0f};
  }

  Json primitive(const Group& g, const std::vector<uint32_t>& tris, size_t m, int texture) {
    Attributes a;
    for (uint32_t ti : tris)
      for (int k = 0; k < 3; ++k) append_vertex(g, ti, k, a);
    auto& [pos, nrm, uv0, uv1, rgb] = a;
    const int mat = material(g.material, m, g.lit, texture);
    Json prim = {{"mode", 4}, {"material", mat}};
    // A normal map needs a tangent space (and TANGENT a NORMAL): written from the triangles,
    // on the source's own texture coordinates.
    std::vector<float> tangents;
    if (g.uv0 && out_["materials"][size_t(mat)].contains("normalTexture")) {
      size_t vertex = 0;
      for (uint32_t ti : tris) {
        const Triangle& t = scene_.triangles[ti];
        const Vec3 p0 = scene_.positions[t.v[0]];
        const Vec3 ng =
            normalize(cross(scene_.positions[t.v[1]] - p0, scene_.positions[t.v[2]] - p0));
        for (int k = 0; k < 3; ++k, ++vertex) {
          if (!g.normals) nrm.insert(nrm.end(), {ng.x, ng.y, ng.z});
          const Vec3 n{nrm[3 * vertex], nrm[3 * vertex + 1], nrm[3 * vertex + 2]};
          const auto tan = tangent(ti, n);
          tangents.insert(tangents.end(), tan.begin(), tan.end());
        }
      }
    }
    prim["attributes"]["POSITION"] = add_accessor(pos, "VEC3", 3, true);
    if (!nrm.empty()) prim["attributes"]["NORMAL"] = add_accessor(nrm, "VEC3", 3, false);
    if (!tangents.empty()) prim["attributes"]["TANGENT"] = add_accessor(tangents, "VEC4", 4, false);
    if (!uv0.empty()) prim["attributes"]["TEXCOORD_0"] = add_accessor(uv0, "VEC2", 2, false);
    if (!uv1.empty()) prim["attributes"]["TEXCOORD_1"] = add_accessor(uv1, "VEC2", 2, false);
    if (!rgb.empty()) prim["attributes"]["COLOR_0"] = add_accessor(rgb, "VEC3", 3, false);
    return prim;
  }

  // -- the source's textures, images and samplers that the copied materials use
  /// Every texture reference ({"index": n} in a material, at any depth) through `f`.
  template <typename F>
  static void each_texture_ref(Json& j, F&& f) {
    if (j.is_object()) {
      if (auto it = j.find("index"); it != j.end() && it->is_number_integer()) f(*it);
      for (auto& [key, value] : j.items())
        if (key != "index") each_texture_ref(value, f);
    } else if (j.is_array()) {
      for (Json& v : j) each_texture_ref(v, f);
    }
  }

  /// Copies the source textures `material` refers to (once each) and renumbers its references.
  void remap_textures(Json& material) {
    const Json& textures = array_of(src_.doc, "textures");
    each_texture_ref(material, [&](Json& index) {
      const int s = index.get<int>();
      if (s < 0 || size_t(s) >= textures.size())
        throw std::runtime_error(source_path_ + ": a material refers to missing texture " +
                                 std::to_string(s));
      auto [it, fresh] = texture_map_.try_emplace(s, 0);
      if (fresh) it->second = copy_texture(textures[size_t(s)], source_path_);
      index = it->second;
    });
  }

  int copy_texture(Json texture, const std::string& source_path) {
    const Json& images = array_of(src_.doc, "images");
    const Json& samplers = array_of(src_.doc, "samplers");
    auto image = [&](Json& ref) {
      const int s = ref.get<int>();
      if (s < 0 || size_t(s) >= images.size())
        throw std::runtime_error(source_path + ": texture refers to missing image " +
                                 std::to_string(s));
      auto [it, fresh] = image_map_.try_emplace(s, 0);
      if (fresh) it->second = push("images", copy_image(images[size_t(s)]));
      ref = it->second;
    };
    if (texture.contains("source")) image(texture["source"]);
    if (texture.contains("extensions"))  // EXT_texture_webp, KHR_texture_basisu, ...
      for (auto& [name, ext] : texture["extensions"].items())
        if (ext.is_object() && ext.contains("source")) image(ext["source"]);
    if (texture.contains("sampler")) {
      const int s = texture["sampler"].get<int>();
      if (s < 0 || size_t(s) >= samplers.size()) {
        texture.erase("sampler");
      } else {
        auto [it, fresh] = sampler_map_.try_emplace(s, 0);
        if (fresh) it->second = add_sampler(samplers[size_t(s)]);
        texture["sampler"] = it->second;
      }
    }
    return push("textures", std::move(texture));
  }

  /// An image as the output refers to it: a uri stays (a relative file is copied later), a
  /// buffer-held image becomes a data URI.
  Json copy_image(Json image) const {
    if (!image.contains("bufferView")) return image;
    const size_t v = image["bufferView"].get<size_t>();
    const tinygltf::BufferView& view = src_.model.bufferViews.at(v);
    const tinygltf::Buffer& buffer = src_.model.buffers.at(size_t(view.buffer));
    const std::string mime = image.value("mimeType", "image/png");
    image.erase("bufferView");
    image["uri"] =
        "data:" + mime + ";base64," + base64(buffer.data.data() + view.byteOffset, view.byteLength);
    return image;
  }

  void finish() {
    if (!bin_.empty())
      out_["buffers"] = Json::array(
          {{{"byteLength", bin_.size()},
            {"uri", "data:application/octet-stream;base64," + base64(bin_.data(), bin_.size())}}});
    out_["scene"] = 0;
    copy_scene_extras();
    Json& extras = out_["scenes"][0]["extras"];
    if (!baked_lights_.empty() && (extras.is_null() || extras.is_object()))
      extras["caustic_baked_lights"] = baked_lights_;
    // extensionsUsed: every extension the output names; required: the source's that remain.
    std::set<std::string> used;
    collect_extensions(out_, used);
    if (!used.empty()) out_["extensionsUsed"] = used;
    Json required = required_extensions(src_.doc, used);
    if (!required.empty()) out_["extensionsRequired"] = required;
  }

  /// The source's default scene's extras (its background) and name, on the output's scene.
  void copy_scene_extras() {
    auto s = src_.doc.find("scenes");
    if (s == src_.doc.end() || !s->is_array() || s->empty()) return;
    const Json& first = (*s)[size_t(std::max(0, src_.doc.value("scene", 0)))];
    if (first.contains("extras")) out_["scenes"][0]["extras"] = first["extras"];  // background
    if (first.contains("name")) out_["scenes"][0]["name"] = first["name"];
  }

  /// The source's required extensions that the output still uses, but for the geometry
  /// compression ones (the geometry is written decoded).
  static Json required_extensions(const Json& doc, const std::set<std::string>& used) {
    Json required = Json::array();
    for (const Json& e : array_of(doc, "extensionsRequired"))
      if (e.is_string() && used.count(e.get<std::string>()) &&
          !geometry_extension(e.get<std::string>()))
        required.push_back(e);
    return required;
  }

  static void collect_extensions(const Json& j, std::set<std::string>& used) {
    if (j.is_object()) {
      for (auto& [key, value] : j.items()) {
        if (key == "extensions" && value.is_object())
          for (auto& [name, v] : value.items()) used.insert(name);
        if (key != "extras") collect_extensions(value, used);
      }
    } else if (j.is_array()) {
      for (const Json& v : j) collect_extensions(v, used);
    }
  }

  Source& src_;
  std::string source_path_;
  const SceneData& scene_;
  const BakeOutput& bake_;
  Json out_ = {{"scenes", Json::array({Json::object()})}};
  std::vector<unsigned char> bin_;
  int lightmap_sampler_ = -1;
  Json baked_lights_ = Json::array();  // lightmap mode: the punctual lights, as metadata
  std::map<std::tuple<uint32_t, long>, int> materials_;
  std::map<int, int> texture_map_, image_map_, sampler_map_;
};

/// Images the output refers to by a relative file path: copied beside it from the source's
/// folder (ours were written there already).
void copy_image_files(const Json& out, const std::string& source, const std::string& out_path) {
  const fs::path src_dir = fs::absolute(fs::path(source)).parent_path();
  const fs::path out_dir = fs::absolute(fs::path(out_path)).parent_path();
  std::error_code ec;
  if (fs::equivalent(src_dir, out_dir, ec)) return;
  for (const Json& im : array_of(out, "images")) {
    const std::string uri = im.value("uri", "");
    if (uri.empty() || uri.rfind("data:", 0) == 0 || fs::path(uri).is_absolute()) continue;
    const fs::path from = src_dir / uri;
    if (!fs::exists(from)) continue;  // one of ours, written beside the output already
    fs::create_directories((out_dir / uri).parent_path());
    fs::copy_file(from, out_dir / uri, fs::copy_options::overwrite_existing);
  }
}

}  // namespace

BakeMode parse_bake_mode(const std::string& name) {
  if (name == "lightmap") return BakeMode::Lightmap;
  if (name == "unlit") return BakeMode::Unlit;
  throw std::invalid_argument("unknown bake mode '" + name + "' (expected lightmap or unlit)");
}

const char* bake_mode_name(BakeMode mode) { return mode == BakeMode::Unlit ? "unlit" : "lightmap"; }

void write_baked_gltf(const std::string& source, const SceneData& scene, const BakeOutput& bake,
                      const std::string& out_path) {
  if (bake.tri_uv1.size() != scene.triangles.size())
    throw std::runtime_error("bake: one set of lightmap coordinates per triangle is needed");
  const size_t mesh_count = !scene.meshes.empty()     ? scene.meshes.size()
                            : scene.triangles.empty() ? 0
                                                      : 1;
  if (bake.meshes.size() != mesh_count)
    throw std::runtime_error("bake: one lightmap per mesh instance is needed");
  Source src = read_source(source);
  const Json out = BakedScene(src, source, scene, bake).build();
  copy_image_files(out, source, out_path);
  write_text_atomic(out_path, out.dump(1) + "\n");
}

}  // namespace caustic
