// The baked-scene writer (see scenes/bake_writer.h and docs/lightmaps.md).
#include "scenes/bake_writer.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "core/stats.h"

namespace caustic {

namespace {

namespace fs = std::filesystem;

/// Images are neither decoded on reading nor re-encoded on writing: their uris are kept.
bool skip_image_load(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;
}
bool skip_image_write(const std::string*, const std::string*, const tinygltf::Image*, bool,
                      std::string*, void*) {
  return false;
}

tinygltf::Model read_model(const std::string& source) {
  std::ifstream in(source, std::ios::binary);
  if (!in) throw std::runtime_error(source + ": cannot be opened");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  tinygltf::TinyGLTF parser;
  parser.SetImageLoader(skip_image_load, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  fs::path dir = fs::path(source).parent_path();
  const bool glb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  bool ok = glb ? parser.LoadBinaryFromMemory(&model, &err, &warn,
                                              reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<unsigned>(bytes.size()), dir.string())
                : parser.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                             static_cast<unsigned>(bytes.size()), dir.string());
  if (!ok) throw std::runtime_error(source + ": cannot be re-read for baking: " + err);
  return model;
}

/// Appends float data to buffer `b` as a new bufferView and accessor; returns the accessor.
int add_accessor(tinygltf::Model& model, int b, const std::vector<float>& values, int type,
                 int components, bool with_bounds) {
  tinygltf::Buffer& buffer = model.buffers[size_t(b)];
  while (buffer.data.size() % 4) buffer.data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = b;
  view.byteOffset = buffer.data.size();
  view.byteLength = values.size() * sizeof(float);
  view.target = TINYGLTF_TARGET_ARRAY_BUFFER;
  const auto* bytes = reinterpret_cast<const unsigned char*>(values.data());
  buffer.data.insert(buffer.data.end(), bytes, bytes + view.byteLength);
  model.bufferViews.push_back(view);
  tinygltf::Accessor a;
  a.bufferView = int(model.bufferViews.size() - 1);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = values.size() / size_t(components);
  a.type = type;
  if (with_bounds) {
    a.minValues.assign(size_t(components), 1e300);
    a.maxValues.assign(size_t(components), -1e300);
    for (size_t i = 0; i < values.size(); ++i) {
      size_t c = i % size_t(components);
      a.minValues[c] = std::min(a.minValues[c], double(values[i]));
      a.maxValues[c] = std::max(a.maxValues[c], double(values[i]));
    }
  }
  model.accessors.push_back(a);
  return int(model.accessors.size() - 1);
}

tinygltf::Value text(const std::string& s) { return tinygltf::Value(s); }

}  // namespace

void write_baked_gltf(const std::string& source, const SceneData& scene, const BakeOutput& bake,
                      const std::string& out_path) {
  if (bake.tri_uv1.size() != scene.triangles.size())
    throw std::runtime_error("bake: one set of lightmap coordinates per triangle is needed");
  tinygltf::Model model = read_model(source);
  const size_t mesh_count = !scene.meshes.empty()     ? scene.meshes.size()
                            : scene.triangles.empty() ? 0
                                                      : 1;
  if (bake.meshes.size() != mesh_count)
    throw std::runtime_error("bake: one lightmap per mesh instance is needed");

  // The default material the loader adds for primitives without one.
  if (scene.materials.size() > model.materials.size()) {
    tinygltf::Material m;
    m.name = "default";
    m.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.8, 1};
    m.pbrMetallicRoughness.metallicFactor = 0;
    m.pbrMetallicRoughness.roughnessFactor = 1;
    model.materials.push_back(m);
  }
  // The world-space copies replace the original mesh references (nodes stay for cameras,
  // lights and hierarchy).
  for (tinygltf::Node& n : model.nodes) n.mesh = -1;
  model.buffers.emplace_back();
  const int buffer = int(model.buffers.size() - 1);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);
  const int sampler_index = int(model.samplers.size() - 1);
  if (model.scenes.empty()) model.scenes.emplace_back();
  const size_t scene_index = model.defaultScene >= 0 ? size_t(model.defaultScene) : 0;

  std::vector<std::vector<uint32_t>> by_mesh(mesh_count);
  for (size_t i = 0; i < scene.triangles.size(); ++i)
    by_mesh[std::min<size_t>(scene.triangles[i].mesh, mesh_count - 1)].push_back(uint32_t(i));
  for (size_t m = 0; m < mesh_count; ++m) {
    if (by_mesh[m].empty()) continue;
    // One primitive per (material, has normals, has TEXCOORD_0), in order of first use.
    std::map<std::tuple<uint32_t, bool, bool>, std::vector<uint32_t>> groups;
    std::vector<std::tuple<uint32_t, bool, bool>> order;
    for (uint32_t ti : by_mesh[m]) {
      const Triangle& t = scene.triangles[ti];
      auto key = std::make_tuple(t.material, t.has_normals, t.has_uvs);
      auto [it, fresh] = groups.try_emplace(key);
      if (fresh) order.push_back(key);
      it->second.push_back(ti);
    }
    tinygltf::Mesh mesh;
    mesh.name = m < scene.meshes.size() ? scene.meshes[m].name : "mesh";
    const BakedLightmap& lm = bake.meshes[m];
    const bool lit = !lm.png.empty();  // the mesh has a lightmap (not all mirror or glass)
    for (const auto& key : order) {
      const auto& tris = groups[key];
      std::vector<float> pos, nrm, uv0, uv1;
      // Ideal specular materials store no photons and have no texels.
      const bool with_uv1 = lit && !scene.materials[std::get<0>(key)].is_specular();
      for (uint32_t ti : tris) {
        const Triangle& t = scene.triangles[ti];
        for (int k = 0; k < 3; ++k) {
          Vec3 p = scene.positions[t.v[k]];
          pos.insert(pos.end(), {p.x, p.y, p.z});
          if (t.has_normals) {
            Vec3 n = scene.normals[t.v[k]];
            nrm.insert(nrm.end(), {n.x, n.y, n.z});
          }
          if (t.has_uvs) uv0.insert(uv0.end(), {scene.uvs[t.v[k]].x, scene.uvs[t.v[k]].y});
          if (with_uv1) uv1.insert(uv1.end(), {bake.tri_uv1[ti][k].x, bake.tri_uv1[ti][k].y});
        }
      }
      tinygltf::Primitive prim;
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      prim.material = int(std::get<0>(key));
      prim.attributes["POSITION"] = add_accessor(model, buffer, pos, TINYGLTF_TYPE_VEC3, 3, true);
      if (!nrm.empty())
        prim.attributes["NORMAL"] = add_accessor(model, buffer, nrm, TINYGLTF_TYPE_VEC3, 3, false);
      if (!uv0.empty())
        prim.attributes["TEXCOORD_0"] =
            add_accessor(model, buffer, uv0, TINYGLTF_TYPE_VEC2, 2, false);
      if (with_uv1)
        prim.attributes["TEXCOORD_1"] =
            add_accessor(model, buffer, uv1, TINYGLTF_TYPE_VEC2, 2, false);
      mesh.primitives.push_back(prim);
    }
    model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = mesh.name;
    node.mesh = int(model.meshes.size() - 1);
    if (!lit) {
      model.nodes.push_back(node);
      model.scenes[scene_index].nodes.push_back(int(model.nodes.size() - 1));
      continue;
    }
    tinygltf::Image image;
    image.uri = lm.png;
    image.mimeType = "image/png";
    image.name = mesh.name + " lightmap";
    model.images.push_back(image);
    tinygltf::Texture texture;
    texture.source = int(model.images.size() - 1);
    texture.sampler = sampler_index;
    texture.name = image.name;
    model.textures.push_back(texture);

    tinygltf::Value::Object info;
    info["texture"] = tinygltf::Value(int(model.textures.size() - 1));
    info["texCoord"] = tinygltf::Value(1);
    info["quantity"] = text("irradiance / pi (radiance leaving a white Lambertian surface)");
    info["unit"] = text("W m^-2 sr^-1");
    info["encoding"] = text("linear = scale * srgb_to_linear(texel)");
    info["scale"] = tinygltf::Value(double(lm.scale));
    info["hdr"] = text(lm.exr);
    info["hdr_quantity"] = text(
        "R G B: irradiance W m^-2 on the front (counter-clockwise) side; "
        "also indirect.*, back.*, back_indirect.*, area (m^2) and valid");
    if (!lm.exr_back.empty()) info["hdr_back"] = text(lm.exr_back);
    tinygltf::Value::Object extras;
    extras["caustic_lightmap"] = tinygltf::Value(info);
    node.extras = tinygltf::Value(extras);
    model.nodes.push_back(node);
    model.scenes[scene_index].nodes.push_back(int(model.nodes.size() - 1));
  }

  // Images the source references by a relative file path: copied beside the output.
  const fs::path src_dir = fs::absolute(fs::path(source)).parent_path();
  const fs::path out_dir = fs::absolute(fs::path(out_path)).parent_path();
  std::error_code ec;
  if (!fs::equivalent(src_dir, out_dir, ec))
    for (const tinygltf::Image& im : model.images) {
      if (im.uri.empty() || im.uri.rfind("data:", 0) == 0 || fs::path(im.uri).is_absolute())
        continue;
      const fs::path from = src_dir / im.uri;
      if (!fs::exists(from)) continue;  // one of ours, written beside the output already
      fs::create_directories((out_dir / im.uri).parent_path());
      fs::copy_file(from, out_dir / im.uri, fs::copy_options::overwrite_existing);
    }

  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(skip_image_write, nullptr);
  std::ostringstream out;
  if (!writer.WriteGltfSceneToStream(&model, out, true, false))
    throw std::runtime_error(out_path + ": the glTF writer failed");
  write_text_atomic(out_path, out.str());
}

}  // namespace caustic
