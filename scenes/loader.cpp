// The glTF loader. Three stages:
//  1. read the file and check its JSON for the faults tinygltf would reject with a vague
//     message (or, for some, read out of bounds): required extensions, buffers, views, ...;
//  2. let tinygltf parse it (buffers and images decoded);
//  3. walk the default scene, validating every accessor, index and number it uses, and
//     build world-space SceneData per docs/scene-conventions.md.
#include "scenes/loader.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

namespace caustic {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Bytes = std::vector<unsigned char>;

constexpr std::array<const char*, 6> kSupportedExtensions = {
    "KHR_lights_punctual",   "KHR_materials_transmission",
    "KHR_materials_ior",     "KHR_materials_emissive_strength",
    "KHR_texture_transform", "KHR_mesh_quantization"};

/// What is used instead of an optional extension the renderer does not support (one warning
/// each; docs/scene-conventions.md lists them).
std::string extension_fallback(const std::string& name) {
  if (name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression")
    return "the file's uncompressed accessors are read";
  if (name == "KHR_texture_basisu" || name == "EXT_texture_webp" || name == "EXT_texture_avif")
    return "each texture's fallback source image is read";
  if (name == "KHR_materials_unlit") return "the material's metallic-roughness model is rendered";
  if (name.rfind("KHR_materials_", 0) == 0)
    return "the core metallic-roughness material is rendered without it";
  if (name == "KHR_materials_variants") return "the default materials are rendered";
  return "it is ignored";
}

// ------------------------------------------------------------------------------------------
// Messages

/// Joins the lines of a (tinygltf) message into one, "; " between them.
std::string one_line(const std::string& text) {
  std::string out;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty()) continue;
    if (!out.empty()) out += "; ";
    out += line;
  }
  return out;
}

std::string first_line(const std::string& text) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    line = one_line(line);
    if (!line.empty()) return line;
  }
  return "(no message)";
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string quote(const std::string& s) { return "\"" + s + "\""; }

std::string vec_text(Vec3 v) { return "(" + num(v.x) + ", " + num(v.y) + ", " + num(v.z) + ")"; }

/// `kind index`, with the object's name when it has one: material 2 "glass".
std::string named(const std::string& kind, size_t index, const std::string& name) {
  std::string s = kind + " " + std::to_string(index);
  return name.empty() ? s : s + " " + quote(name);
}

std::string primitive_element(int mesh, int primitive) {
  return "mesh " + std::to_string(mesh) + " primitive " + std::to_string(primitive);
}

/// Formats errors and warnings about one file. Warnings are held until the load succeeds, so
/// that a failing file prints exactly one line (its error).
class Report {
 public:
  explicit Report(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void error(const std::string& element, const std::string& reason) const {
    throw SceneError(one_line(file_ + ": " + element + ": " + reason));
  }
  void warn(const std::string& element, const std::string& reason) {
    warnings_.push_back(one_line(file_ + ": " + element + ": " + reason));
  }
  void print_warnings() const {
    for (const std::string& w : warnings_) std::cerr << "caustic: warning: " << w << "\n";
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<std::string> warnings_;
};

// ------------------------------------------------------------------------------------------
// Stage 1: the file and its JSON

Bytes read_file(const Report& report) {
  std::error_code ec;
  if (!fs::exists(report.file(), ec)) report.error("file", "not found");
  if (fs::is_directory(report.file(), ec)) report.error("file", "is a directory, not a glTF file");
  std::ifstream in(report.file(), std::ios::binary);
  if (!in) report.error("file", std::string("cannot be opened: ") + std::strerror(errno));
  Bytes bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) report.error("file", "read error");
  if (bytes.size() > UINT32_MAX) report.error("file", "is larger than 4 GiB (tinygltf's limit)");
  return bytes;
}

uint32_t read_u32(const Bytes& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 |
         uint32_t(b[at + 3]) << 24;
}

bool is_glb(const Bytes& b) { return b.size() >= 4 && std::memcmp(b.data(), "glTF", 4) == 0; }

/// The JSON chunk and BIN chunk size of a well-formed GLB; nullopt if the header is broken
/// (tinygltf then reports what is wrong).
struct GlbChunks {
  std::string json;
  size_t bin_size = 0;
};
std::optional<GlbChunks> glb_chunks(const Bytes& b) {
  constexpr uint32_t kJson = 0x4E4F534A, kBin = 0x004E4942;
  if (b.size() < 20 || read_u32(b, 4) != 2) return std::nullopt;
  size_t total = std::min<size_t>(read_u32(b, 8), b.size());
  size_t json_len = read_u32(b, 12);
  if (read_u32(b, 16) != kJson || 20 + json_len > total) return std::nullopt;
  GlbChunks chunks{std::string(b.begin() + 20, b.begin() + 20 + long(json_len)), 0};
  size_t bin_at = 20 + ((json_len + 3) & ~size_t(3));
  if (bin_at + 8 <= total && read_u32(b, bin_at + 4) == kBin)
    chunks.bin_size = std::min<size_t>(read_u32(b, bin_at), total - bin_at - 8);
  return chunks;
}

const Json& member_array(const Json& object, const char* key) {
  static const Json empty = Json::array();
  if (!object.is_object()) return empty;
  auto it = object.find(key);
  return it != object.end() && it->is_array() ? *it : empty;
}

bool is_count(const Json& j) { return j.is_number_integer() && j.get<int64_t>() >= 0; }

std::string percent_decode(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(uri[i + 1]) &&
        std::isxdigit(uri[i + 2])) {
      out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

/// Bytes a base64 data URI holds, or nullopt if it is not one tinygltf can decode.
std::optional<size_t> data_uri_size(const std::string& uri) {
  static const std::array<const char*, 7> kPrefixes = {"data:application/octet-stream;base64,",
                                                       "data:application/gltf-buffer;base64,",
                                                       "data:image/jpeg;base64,",
                                                       "data:image/png;base64,",
                                                       "data:image/bmp;base64,",
                                                       "data:image/gif;base64,",
                                                       "data:text/plain;base64,"};
  for (const char* prefix : kPrefixes) {
    if (uri.rfind(prefix, 0) != 0) continue;
    std::string_view data = std::string_view(uri).substr(std::strlen(prefix));
    size_t padding = 0;
    while (!data.empty() && data.back() == '=' && padding < 2) data.remove_suffix(1), ++padding;
    for (char c : data)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '/') return std::nullopt;
    return data.size() * 3 / 4;
  }
  return std::nullopt;
}

void check_asset(const Report& report, const Json& doc) {
  const char* kWhat = "not a glTF 2.0 file";
  if (!doc.is_object()) report.error(kWhat, "the top level is not a JSON object");
  auto asset = doc.find("asset");
  if (asset == doc.end() || !asset->is_object()) report.error(kWhat, "it has no \"asset\" object");
  auto version = asset->find("version");
  if (version == asset->end() || !version->is_string())
    report.error(kWhat, "asset.version is missing");
  if (version->get<std::string>().rfind("2.", 0) != 0)
    report.error(kWhat, "asset.version is " + quote(version->get<std::string>()));
}

bool supported_extension(const std::string& name) {
  return std::any_of(kSupportedExtensions.begin(), kSupportedExtensions.end(),
                     [&](const char* s) { return name == s; });
}

void check_required_extensions(const Report& report, const Json& doc) {
  for (const Json& ext : member_array(doc, "extensionsRequired")) {
    std::string name = ext.is_string() ? ext.get<std::string>() : ext.dump();
    if (name == "KHR_draco_mesh_compression")
      report.error("extensionsRequired",
                   "extension KHR_draco_mesh_compression is required by the file but not "
                   "supported: Debian's tinygltf is built without Draco (decompress it first, "
                   "e.g. gltf-transform copy IN OUT)");
    if (!supported_extension(name)) {
      std::string list;
      for (const char* s : kSupportedExtensions)
        list += (list.empty() ? "" : ", ") + std::string(s);
      report.error("extensionsRequired",
                   "extension " + name +
                       " is required by the file but not supported (supported: " + list + ")");
    }
  }
}

void check_external_buffer(const Report& report, const std::string& element, const std::string& uri,
                           const fs::path& dir, uint64_t byte_length) {
  fs::path file = dir / percent_decode(uri);
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    report.error(element,
                 "file " + quote(uri) + " not found (looked for " + quote(file.string()) + ")");
  uint64_t size = fs::file_size(file, ec);
  if (ec) report.error(element, "file " + quote(file.string()) + " cannot be read");
  if (size != byte_length)
    report.error(element, "file " + quote(uri) + " has " + std::to_string(size) +
                              " bytes but the buffer's byteLength is " +
                              std::to_string(byte_length));
}

void check_buffers(const Report& report, const Json& doc, const fs::path& dir,
                   const std::optional<GlbChunks>& glb) {
  const Json& buffers = member_array(doc, "buffers");
  for (size_t i = 0; i < buffers.size(); ++i) {
    const Json& b = buffers[i];
    std::string element = "buffer " + std::to_string(i);
    if (!b.is_object()) report.error(element, "is not a JSON object");
    if (!b.contains("byteLength") || !is_count(b["byteLength"]) || b["byteLength"] == 0)
      report.error(element, "byteLength is missing or not a positive integer");
    uint64_t length = b["byteLength"].get<uint64_t>();
    if (!b.contains("uri")) {
      if (!glb) report.error(element, "has no uri (only a .glb's buffer 0 may omit it)");
      if (i != 0) report.error(element, "has no uri (only buffer 0 may use the GLB BIN chunk)");
      if (length > glb->bin_size)
        report.error(element, "byteLength " + std::to_string(length) +
                                  " exceeds the GLB BIN chunk's " + std::to_string(glb->bin_size) +
                                  " bytes");
      continue;
    }
    if (!b["uri"].is_string()) report.error(element, "uri is not a string");
    std::string uri = b["uri"].get<std::string>();
    if (uri.rfind("data:", 0) == 0) {
      std::optional<size_t> size = data_uri_size(uri);
      if (!size)
        report.error(element,
                     "uri is not a base64 data URI tinygltf can read "
                     "(data:application/octet-stream;base64,...)");
      if (*size != length)
        report.error(element, "data URI holds " + std::to_string(*size) +
                                  " bytes but byteLength is " + std::to_string(length));
    } else {
      check_external_buffer(report, element, uri, dir, length);
    }
  }
}

/// The byteStride of bufferView `v`, if it has one: a multiple of 4 in [4, 252].
void check_byte_stride(const Report& report, const std::string& element, const Json& v) {
  if (!v.contains("byteStride")) return;
  const Json& s = v["byteStride"];
  if (!is_count(s) || s.get<int64_t>() < 4 || s.get<int64_t>() > 252 || s.get<int64_t>() % 4)
    report.error(element, "byteStride " + s.dump() + " is not a multiple of 4 in [4, 252]");
}

/// bufferView `v`'s buffer index, which must name one of `buffers`.
size_t view_buffer(const Report& report, const std::string& element, const Json& v,
                   const Json& buffers) {
  if (!v.contains("buffer") || !is_count(v["buffer"]))
    report.error(element, "buffer is missing or not an index");
  size_t buffer = v["buffer"].get<size_t>();
  if (buffer >= buffers.size())
    report.error(element, "buffer " + std::to_string(buffer) + " does not exist (the file has " +
                              std::to_string(buffers.size()) + " buffers)");
  return buffer;
}

void check_buffer_view(const Report& report, const std::string& element, const Json& v,
                       const Json& buffers) {
  if (!v.is_object()) report.error(element, "is not a JSON object");
  size_t buffer = view_buffer(report, element, v, buffers);
  if (!v.contains("byteLength") || !is_count(v["byteLength"]) || v["byteLength"] == 0)
    report.error(element, "byteLength is missing or not a positive integer");
  if (v.contains("byteOffset") && !is_count(v["byteOffset"]))
    report.error(element, "byteOffset is not a non-negative integer");
  check_byte_stride(report, element, v);
  uint64_t end = v.value("byteOffset", uint64_t(0)) + v["byteLength"].get<uint64_t>();
  uint64_t size = buffers[buffer].value("byteLength", uint64_t(0));
  if (end > size)
    report.error(element, "byteOffset + byteLength = " + std::to_string(end) + " > buffer " +
                              std::to_string(buffer) + " byteLength " + std::to_string(size));
}

void check_buffer_views(const Report& report, const Json& doc) {
  const Json& buffers = member_array(doc, "buffers");
  const Json& views = member_array(doc, "bufferViews");
  for (size_t i = 0; i < views.size(); ++i)
    check_buffer_view(report, "bufferView " + std::to_string(i), views[i], buffers);
}

/// An accessor's sparse member, if it has one: count, indices {bufferView, componentType} and
/// values {bufferView}.
void check_sparse(const Report& report, const std::string& element, const Json& a) {
  if (!a.contains("sparse")) return;
  const Json& s = a["sparse"];
  bool ok = s.is_object() && s.contains("count") && is_count(s["count"]) && s.contains("indices") &&
            s["indices"].is_object() && s["indices"].contains("bufferView") &&
            s["indices"].contains("componentType") && s.contains("values") &&
            s["values"].is_object() && s["values"].contains("bufferView");
  if (!ok)
    report.error(element,
                 "sparse needs count, indices {bufferView, componentType} and "
                 "values {bufferView}");
}

/// An accessor's type: one of SCALAR, VEC2-4, MAT2-4.
void check_accessor_type(const Report& report, const std::string& element, const Json& a) {
  static const std::array<const char*, 7> kTypes = {"SCALAR", "VEC2", "VEC3", "VEC4",
                                                    "MAT2",   "MAT3", "MAT4"};
  std::string type =
      a.contains("type") && a["type"].is_string() ? a["type"].get<std::string>() : std::string();
  if (std::none_of(kTypes.begin(), kTypes.end(), [&](const char* t) { return type == t; }))
    report.error(element, "type " + quote(type) + " is not SCALAR, VEC2-4 or MAT2-4");
}

void check_accessor(const Report& report, const std::string& element, const Json& a) {
  if (!a.is_object()) report.error(element, "is not a JSON object");
  if (!a.contains("componentType") || !a["componentType"].is_number_integer() ||
      a["componentType"] < TINYGLTF_COMPONENT_TYPE_BYTE ||
      a["componentType"] > TINYGLTF_COMPONENT_TYPE_DOUBLE)
    report.error(element, "componentType is missing or not a glTF component type");
  if (!a.contains("count") || !is_count(a["count"]))
    report.error(element, "count is missing or not a non-negative integer");
  check_accessor_type(report, element, a);
  if (a.contains("byteOffset") && !is_count(a["byteOffset"]))
    report.error(element, "byteOffset is not a non-negative integer");
  check_sparse(report, element, a);
}

void check_accessors(const Report& report, const Json& doc) {
  const Json& accessors = member_array(doc, "accessors");
  for (size_t i = 0; i < accessors.size(); ++i)
    check_accessor(report, "accessor " + std::to_string(i), accessors[i]);
}

void check_meshes(const Report& report, const Json& doc) {
  const Json& accessors = member_array(doc, "accessors");
  const Json& views = member_array(doc, "bufferViews");
  const Json& meshes = member_array(doc, "meshes");
  for (size_t m = 0; m < meshes.size(); ++m) {
    const Json& primitives = member_array(meshes[m], "primitives");
    for (size_t p = 0; p < primitives.size(); ++p) {
      const Json& prim = primitives[p];
      std::string element = primitive_element(int(m), int(p));
      if (!prim.is_object() || !prim.contains("attributes") || !prim["attributes"].is_object())
        report.error(element, "has no attributes object");
      for (const auto& [name, value] : prim["attributes"].items())
        if (!is_count(value))
          report.error(element, "attribute " + name + " is not an accessor index");
      if (!prim.contains("indices")) continue;
      if (!is_count(prim["indices"]) || prim["indices"].get<size_t>() >= accessors.size())
        report.error(element, "indices accessor " + prim["indices"].dump() +
                                  " does not exist (the file has " +
                                  std::to_string(accessors.size()) + " accessors)");
      const Json& a = accessors[prim["indices"].get<size_t>()];
      if (!a.contains("bufferView") || !is_count(a["bufferView"]) ||
          a["bufferView"].get<size_t>() >= views.size())
        report.error(element, "indices accessor " + prim["indices"].dump() +
                                  " has no valid bufferView (index accessors need one)");
    }
  }
}

void check_materials(const Report& report, const Json& doc) {
  const Json& materials = member_array(doc, "materials");
  for (size_t i = 0; i < materials.size(); ++i) {
    const Json& m = materials[i];
    if (!m.is_object()) report.error("material " + std::to_string(i), "is not a JSON object");
    if (m.contains("emissiveFactor") &&
        (!m["emissiveFactor"].is_array() || m["emissiveFactor"].size() != 3))
      report.error(named("material", i, m.value("name", "")),
                   "emissiveFactor must be an array of 3 numbers");
  }
}

void check_cameras(const Report& report, const Json& doc) {
  const Json& cameras = member_array(doc, "cameras");
  for (size_t i = 0; i < cameras.size(); ++i) {
    const Json& c = cameras[i];
    std::string element = "camera " + std::to_string(i);
    std::string type = c.is_object() ? c.value("type", "") : "";
    if (type != "perspective" && type != "orthographic")
      report.error(element, "type " + quote(type) + " is not \"perspective\" or \"orthographic\"");
    if (!c.contains(type) || !c[type].is_object())
      report.error(element, "has no " + quote(type) + " object");
    const Json& params = c[type];
    std::vector<const char*> required = {"yfov", "znear"};
    if (type == "orthographic") required = {"xmag", "ymag", "zfar", "znear"};
    for (const char* key : required)
      if (!params.contains(key) || !params[key].is_number())
        report.error(element, type + "." + key + " is missing or not a number");
  }
}

void check_lights(const Report& report, const Json& doc) {
  auto ext = doc.find("extensions");
  if (ext == doc.end() || !ext->is_object() || !ext->contains("KHR_lights_punctual")) return;
  const Json& lights = member_array((*ext)["KHR_lights_punctual"], "lights");
  for (size_t i = 0; i < lights.size(); ++i) {
    const Json& l = lights[i];
    std::string element = "light " + std::to_string(i);
    std::string type = l.is_object() ? l.value("type", "") : "";
    if (type != "point" && type != "spot" && type != "directional")
      report.error(element, "type " + quote(type) + " is not point, spot or directional");
    if (type == "spot" && (!l.contains("spot") || !l["spot"].is_object()))
      report.error(element, "a spot light needs a \"spot\" object");
  }
}

void check_images(const Report& report, const Json& doc) {
  const Json& images = member_array(doc, "images");
  const Json& views = member_array(doc, "bufferViews");
  for (size_t i = 0; i < images.size(); ++i) {
    const Json& im = images[i];
    std::string element = "image " + std::to_string(i);
    if (!im.is_object() || im.contains("uri") == im.contains("bufferView"))
      report.error(element, "needs exactly one of uri and bufferView");
    if (im.contains("bufferView") &&
        (!is_count(im["bufferView"]) || im["bufferView"].get<size_t>() >= views.size()))
      report.error(element, "bufferView " + im["bufferView"].dump() + " does not exist");
  }
}

/// Structural checks on the raw JSON, in the order a reader would want the first fault.
void check_json(const Report& report, const Json& doc, const fs::path& dir,
                const std::optional<GlbChunks>& glb) {
  check_asset(report, doc);
  check_required_extensions(report, doc);
  try {
    check_buffers(report, doc, dir, glb);
    check_buffer_views(report, doc);
    check_accessors(report, doc);
    check_meshes(report, doc);
    check_materials(report, doc);
    check_cameras(report, doc);
    check_lights(report, doc);
    check_images(report, doc);
  } catch (const Json::exception& e) {  // a property of the wrong JSON type
    report.error("invalid glTF", e.what());
  }
}

/// One warning for each extension the file uses but does not require and the renderer does not
/// support, naming the fallback.
void warn_optional_extensions(Report& report, const Json& doc) {
  const Json& required = member_array(doc, "extensionsRequired");
  for (const Json& ext : member_array(doc, "extensionsUsed")) {
    if (!ext.is_string() || supported_extension(ext.get<std::string>())) continue;
    if (std::find(required.begin(), required.end(), ext) != required.end()) continue;
    const std::string name = ext.get<std::string>();
    report.warn("extensionsUsed",
                "extension " + name + " is not supported; " + extension_fallback(name));
  }
}

// ------------------------------------------------------------------------------------------
// Stage 2: tinygltf

void fail_from_tinygltf(const Report& report, const std::string& err, bool json_valid) {
  if (!json_valid) report.error("not a glTF 2.0 file", first_line(err));
  std::smatch match;
  static const std::regex kImage(R"(image\[(\d+)\])");
  std::string text = one_line(err);
  if (std::regex_search(text, match, kImage))
    report.error("image " + match[1].str(), "cannot be decoded (" + text + ")");
  report.error("invalid glTF", text.empty() ? "tinygltf rejected the file" : text);
}

tinygltf::Model parse_with_tinygltf(Report& report, const Bytes& bytes, const fs::path& dir,
                                    bool json_valid) {
  tinygltf::TinyGLTF parser;
  tinygltf::Model model;
  std::string err, warn;
  bool ok = is_glb(bytes)
                ? parser.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                              static_cast<unsigned>(bytes.size()), dir.string())
                : parser.LoadASCIIFromString(&model, &err, &warn,
                                             reinterpret_cast<const char*>(bytes.data()),
                                             static_cast<unsigned>(bytes.size()), dir.string());
  if (!ok) fail_from_tinygltf(report, err, json_valid);
  std::istringstream lines(warn);
  for (std::string line; std::getline(lines, line);)
    if (!one_line(line).empty()) report.warn("tinygltf", line);
  return model;
}

// ------------------------------------------------------------------------------------------
// Stage 3a: accessors

struct AccessorRule {
  const char* role;  // "POSITION", "NORMAL", "TEXCOORD_0", "indices"
  int type;          // TINYGLTF_TYPE_*
  std::vector<int> component_types;
  bool integers_normalized;  // integer components must be `normalized` (TEXCOORD_0)
};

const AccessorRule kPositionRule{
    "POSITION", TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT}, false};
const AccessorRule kNormalRule{
    "NORMAL", TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT}, false};
const AccessorRule kTexcoordRule{
    "TEXCOORD_0",
    TINYGLTF_TYPE_VEC2,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
    true};
const AccessorRule kTexcoord1Rule{
    "TEXCOORD_1",
    TINYGLTF_TYPE_VEC2,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
    true};
// KHR_mesh_quantization: integer positions, normals and texture coordinates.
const AccessorRule kQuantizedPositionRule{
    "POSITION",
    TINYGLTF_TYPE_VEC3,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
    false};
const AccessorRule kQuantizedNormalRule{
    "NORMAL",
    TINYGLTF_TYPE_VEC3,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT},
    true};
const AccessorRule kQuantizedTexcoordRule{
    "TEXCOORD_0",
    TINYGLTF_TYPE_VEC2,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
    false};
const AccessorRule kColorRule{"COLOR_0",
                              TINYGLTF_TYPE_VEC3,  // or VEC4 (read_colors)
                              {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                              true};

bool uses_extension(const tinygltf::Model& model, const char* name) {
  return std::find(model.extensionsUsed.begin(), model.extensionsUsed.end(), name) !=
         model.extensionsUsed.end();
}

const AccessorRule kIndexRule{
    "indices",
    TINYGLTF_TYPE_SCALAR,
    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
    false};

std::string component_type_name(int t) {
  switch (t) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return "BYTE (5120)";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return "UNSIGNED_BYTE (5121)";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return "SHORT (5122)";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return "UNSIGNED_SHORT (5123)";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return "UNSIGNED_INT (5125)";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return "FLOAT (5126)";
    default:
      return std::to_string(t);
  }
}

std::string type_name(int t) {
  switch (t) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    default:
      return "MAT" + std::to_string(t == TINYGLTF_TYPE_MAT2 ? 2 : t == TINYGLTF_TYPE_MAT3 ? 3 : 4);
  }
}

size_t component_size(int t) {
  switch (t) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

/// One component, as glTF defines normalized integers (unsigned to [0, 1], signed to [-1, 1]).
double read_component(const unsigned char* p, int type, bool normalized) {
  auto load = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    return v;
  };
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      double v = load(int8_t());
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      double v = load(uint8_t());
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      double v = load(int16_t());
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      double v = load(uint16_t());
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return double(load(uint32_t()));
    default:
      return double(load(float()));
  }
}

/// An accessor's elements as doubles: integers exact, normalized integers mapped.
struct AccessorValues {
  size_t count = 0;
  int components = 0;
  std::vector<double> data;
  double at(size_t i, int c) const { return data[i * size_t(components) + size_t(c)]; }
  Vec3 vec3(size_t i) const { return {float(at(i, 0)), float(at(i, 1)), float(at(i, 2))}; }
};

/// Reads elements from a bufferView after checking that they lie inside it (and it inside its
/// buffer). `what` names the data in messages ("POSITION accessor 3").
class ViewReader {
 public:
  ViewReader(const tinygltf::Model& model, const Report& report, std::string element,
             std::string what)
      : model_(model), report_(report), element_(std::move(element)), what_(std::move(what)) {}

  /// Where `count` elements of `elem_size` bytes start, checked to lie inside the bufferView
  /// (and it inside its buffer). `packed` ignores the view's byteStride (sparse arrays).
  struct Span {
    const unsigned char* data;
    size_t stride;
  };
  Span locate(int view_index, size_t offset, size_t count, size_t elem_size, bool packed) const {
    std::string name = "bufferView " + std::to_string(view_index);
    if (view_index < 0 || size_t(view_index) >= model_.bufferViews.size())
      error(name + " does not exist (the file has " + std::to_string(model_.bufferViews.size()) +
            " bufferViews)");
    const tinygltf::BufferView& view = model_.bufferViews[size_t(view_index)];
    if (view.buffer < 0 || size_t(view.buffer) >= model_.buffers.size())
      error(name + " refers to missing buffer " + std::to_string(view.buffer));
    const tinygltf::Buffer& buffer = model_.buffers[size_t(view.buffer)];
    if (view.byteOffset + view.byteLength > buffer.data.size())
      error(name + " (byteOffset " + std::to_string(view.byteOffset) + " + byteLength " +
            std::to_string(view.byteLength) + ") lies outside buffer " +
            std::to_string(view.buffer) + " of " + std::to_string(buffer.data.size()) + " bytes");
    size_t stride = packed || view.byteStride == 0 ? elem_size : view.byteStride;
    if (stride < elem_size)
      error("byteStride " + std::to_string(stride) + " of " + name +
            " is smaller than the element size " + std::to_string(elem_size));
    bool fits = offset <= view.byteLength && elem_size <= view.byteLength - offset &&
                (count - 1) <= (view.byteLength - offset - elem_size) / stride;
    if (!fits)
      error("byteOffset " + std::to_string(offset) + " + stride " + std::to_string(stride) +
            " x (count " + std::to_string(count) + " - 1) + element size " +
            std::to_string(elem_size) + " = " +
            num(double(offset) + double(stride) * double(count - 1) + double(elem_size)) + " > " +
            name + " byteLength " + std::to_string(view.byteLength));
    return {buffer.data.data() + view.byteOffset + offset, stride};
  }
  [[noreturn]] void error(const std::string& reason) const {
    report_.error(element_, what_ + ": " + reason);
  }

 private:
  const tinygltf::Model& model_;
  const Report& report_;
  std::string element_, what_;
};

void check_accessor_kind(const ViewReader& reader, const tinygltf::Accessor& a,
                         const AccessorRule& rule) {
  if (a.type != rule.type)
    reader.error("type is " + type_name(a.type) + ", expected " + type_name(rule.type));
  const auto& allowed = rule.component_types;
  if (std::find(allowed.begin(), allowed.end(), a.componentType) == allowed.end()) {
    std::string list;
    for (int t : allowed) list += (list.empty() ? "" : " or ") + component_type_name(t);
    reader.error("componentType is " + component_type_name(a.componentType) + ", expected " + list);
  }
  if (rule.integers_normalized && a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !a.normalized)
    reader.error("integer components must be normalized");
  if (a.count == 0) reader.error("count is 0");
}

/// Overwrites the elements a sparse accessor substitutes.
void apply_sparse(const ViewReader& reader, const tinygltf::Accessor& a, AccessorValues& values) {
  const auto& s = a.sparse;
  if (s.count <= 0 || size_t(s.count) > a.count)
    reader.error("sparse count " + std::to_string(s.count) + " is not in [1, " +
                 std::to_string(a.count) + "]");
  int index_type = s.indices.componentType;
  if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    reader.error("sparse indices componentType " + component_type_name(index_type) +
                 " is not an unsigned integer type");
  size_t n = size_t(s.count), isize = component_size(index_type);
  size_t csize = component_size(a.componentType), esize = csize * size_t(values.components);
  const unsigned char* indices =
      reader.locate(s.indices.bufferView, size_t(std::max(0, s.indices.byteOffset)), n, isize, true)
          .data;
  const unsigned char* data =
      reader.locate(s.values.bufferView, size_t(std::max(0, s.values.byteOffset)), n, esize, true)
          .data;
  for (size_t k = 0; k < n; ++k) {
    auto target = size_t(read_component(indices + k * isize, index_type, false));
    if (target >= a.count)
      reader.error("sparse index " + std::to_string(target) + " >= count " +
                   std::to_string(a.count));
    for (int c = 0; c < values.components; ++c)
      values.data[target * size_t(values.components) + size_t(c)] =
          read_component(data + k * esize + size_t(c) * csize, a.componentType, a.normalized);
  }
}

/// Most elements an accessor without a bufferView (all zeros) may claim.
constexpr size_t kMaxZeroElements = size_t(1) << 26;

AccessorValues read_accessor(const tinygltf::Model& model, const Report& report,
                             const std::string& element, int index, const AccessorRule& rule) {
  ViewReader reader(model, report, element,
                    std::string(rule.role) + " accessor " + std::to_string(index));
  if (index < 0 || size_t(index) >= model.accessors.size())
    reader.error("does not exist (the file has " + std::to_string(model.accessors.size()) +
                 " accessors)");
  const tinygltf::Accessor& a = model.accessors[size_t(index)];
  check_accessor_kind(reader, a, rule);
  AccessorValues values;
  values.count = a.count;
  values.components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  size_t csize = component_size(a.componentType), esize = csize * size_t(values.components);
  std::optional<ViewReader::Span> span;
  if (a.bufferView >= 0)
    span = reader.locate(a.bufferView, a.byteOffset, a.count, esize, false);
  else if (a.count > kMaxZeroElements)  // no bufferView: zeros (plus sparse substitutions)
    reader.error("count " + std::to_string(a.count) + " without a bufferView is implausible");
  values.data.assign(a.count * size_t(values.components), 0.0);
  if (span) {
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < values.components; ++c)
        values.data[i * size_t(values.components) + size_t(c)] = read_component(
            span->data + i * span->stride + size_t(c) * csize, a.componentType, a.normalized);
  }
  if (a.sparse.isSparse) apply_sparse(reader, a, values);
  return values;
}

// ------------------------------------------------------------------------------------------
// Stage 3b: primitives in their mesh's own space

struct LocalPrimitive {
  int mesh = 0, primitive = 0;
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  // empty: none
  std::vector<Vec2> uvs;      // empty: none
  std::vector<Vec2> uv1s;     // TEXCOORD_1 (lightmap atlas); empty: none
  std::vector<Color> colors;  // COLOR_0; empty: none
  std::vector<std::array<uint32_t, 3>> triangles;
  int material = -1;  // glTF material index, -1: none
};

std::string mode_name(int mode) {
  static const std::array<const char*, 7> kNames = {
      "points", "lines", "line loop", "line strip", "triangles", "triangle strip", "triangle fan"};
  return mode >= 0 && mode < 7 ? kNames[size_t(mode)] : "unknown";
}

std::optional<int> attribute(const tinygltf::Primitive& prim, const char* name) {
  auto it = prim.attributes.find(name);
  if (it == prim.attributes.end()) return std::nullopt;
  return it->second;
}

std::vector<Vec3> read_positions(const tinygltf::Model& model, const Report& report,
                                 const std::string& element, int index, const AccessorRule& rule) {
  AccessorValues v = read_accessor(model, report, element, index, rule);
  std::vector<Vec3> positions(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    positions[i] = v.vec3(i);
    if (!is_finite(positions[i]))
      report.error(element, "POSITION of vertex " + std::to_string(i) + " is not finite " +
                                vec_text(positions[i]));
  }
  return positions;
}

void check_count(const Report& report, const std::string& element, const char* role, size_t count,
                 size_t vertices) {
  if (count != vertices)
    report.error(element, std::string(role) + " has " + std::to_string(count) +
                              " elements but POSITION has " + std::to_string(vertices));
}

/// The primitive's normals, or none (with a warning) if any is not a finite non-zero vector.
std::vector<Vec3> read_normals(const tinygltf::Model& model, Report& report,
                               const std::string& element, int index, size_t vertices,
                               const AccessorRule& rule) {
  AccessorValues v = read_accessor(model, report, element, index, rule);
  check_count(report, element, "NORMAL", v.count, vertices);
  std::vector<Vec3> normals(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    Vec3 n = v.vec3(i);
    float len = length(n);
    if (!std::isfinite(len) || len == 0) {
      report.warn(element, "NORMAL of vertex " + std::to_string(i) + " is " + vec_text(n) +
                               "; the primitive is shaded with geometric normals");
      return {};
    }
    normals[i] = n / len;
  }
  return normals;
}

std::vector<Vec2> read_uvs(const tinygltf::Model& model, const Report& report,
                           const std::string& element, int index, size_t vertices,
                           const AccessorRule& rule = kTexcoordRule) {
  AccessorValues v = read_accessor(model, report, element, index, rule);
  check_count(report, element, rule.role, v.count, vertices);
  std::vector<Vec2> uvs(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    uvs[i] = {float(v.at(i, 0)), float(v.at(i, 1))};
    if (!std::isfinite(uvs[i].x) || !std::isfinite(uvs[i].y))
      report.error(element,
                   std::string(rule.role) + " of vertex " + std::to_string(i) + " is not finite");
  }
  return uvs;
}

/// COLOR_0: linear RGB (an alpha channel is read and dropped).
std::vector<Color> read_colors(const tinygltf::Model& model, const Report& report,
                               const std::string& element, int index, size_t vertices) {
  AccessorRule rule = kColorRule;
  if (index >= 0 && size_t(index) < model.accessors.size() &&
      model.accessors[size_t(index)].type == TINYGLTF_TYPE_VEC4)
    rule.type = TINYGLTF_TYPE_VEC4;
  AccessorValues v = read_accessor(model, report, element, index, rule);
  check_count(report, element, "COLOR_0", v.count, vertices);
  std::vector<Color> colors(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    colors[i] = v.vec3(i);
    if (!is_finite(colors[i]) || min_component(colors[i]) < 0)
      report.error(element, "COLOR_0 of vertex " + std::to_string(i) + " is not a colour " +
                                vec_text(colors[i]));
  }
  return colors;
}

std::vector<std::array<uint32_t, 3>> read_triangles(const tinygltf::Model& model,
                                                    const Report& report,
                                                    const std::string& element, int indices,
                                                    size_t vertices) {
  std::vector<uint32_t> list;
  if (indices < 0) {
    if (vertices % 3 != 0)
      report.error(element, "POSITION count " + std::to_string(vertices) +
                                " is not a multiple of 3 (non-indexed triangles)");
    list.resize(vertices);
    for (size_t i = 0; i < vertices; ++i) list[i] = uint32_t(i);
  } else {
    AccessorValues v = read_accessor(model, report, element, indices, kIndexRule);
    if (v.count % 3 != 0)
      report.error(element, "indices accessor " + std::to_string(indices) + " count " +
                                std::to_string(v.count) + " is not a multiple of 3");
    list.resize(v.count);
    for (size_t i = 0; i < v.count; ++i) {
      double index = v.at(i, 0);
      if (index >= double(vertices))
        report.error(element,
                     "index " + num(index) + " >= vertex count " + std::to_string(vertices));
      list[i] = uint32_t(index);
    }
  }
  std::vector<std::array<uint32_t, 3>> triangles(list.size() / 3);
  for (size_t t = 0; t < triangles.size(); ++t)
    triangles[t] = {list[3 * t], list[3 * t + 1], list[3 * t + 2]};
  return triangles;
}

/// A triangle primitive decoded and validated; nullopt (with a warning) for other modes.
std::optional<LocalPrimitive> decode_primitive(const tinygltf::Model& model, Report& report,
                                               int mesh, int index) {
  const tinygltf::Primitive& prim = model.meshes[size_t(mesh)].primitives[size_t(index)];
  std::string element = primitive_element(mesh, index);
  if (prim.mode != -1 && prim.mode != TINYGLTF_MODE_TRIANGLES) {
    report.warn(element, "mode " + std::to_string(prim.mode) + " (" + mode_name(prim.mode) +
                             ") is not triangles (4); the primitive is skipped");
    return std::nullopt;
  }
  std::optional<int> position = attribute(prim, "POSITION");
  if (!position) report.error(element, "has no POSITION attribute");
  if (prim.material >= 0 && size_t(prim.material) >= model.materials.size())
    report.error(element, "material " + std::to_string(prim.material) +
                              " does not exist (the file has " +
                              std::to_string(model.materials.size()) + " materials)");
  LocalPrimitive p;
  p.mesh = mesh;
  p.primitive = index;
  p.material = prim.material;
  const bool quantized = uses_extension(model, "KHR_mesh_quantization");
  p.positions = read_positions(model, report, element, *position,
                               quantized ? kQuantizedPositionRule : kPositionRule);
  if (auto normal = attribute(prim, "NORMAL"))
    p.normals = read_normals(model, report, element, *normal, p.positions.size(),
                             quantized ? kQuantizedNormalRule : kNormalRule);
  if (auto uv = attribute(prim, "TEXCOORD_0"))
    p.uvs = read_uvs(model, report, element, *uv, p.positions.size(),
                     quantized ? kQuantizedTexcoordRule : kTexcoordRule);
  if (auto uv1 = attribute(prim, "TEXCOORD_1")) {
    AccessorRule rule = quantized ? kQuantizedTexcoordRule : kTexcoord1Rule;
    rule.role = "TEXCOORD_1";
    p.uv1s = read_uvs(model, report, element, *uv1, p.positions.size(), rule);
  }
  if (auto color = attribute(prim, "COLOR_0"))
    p.colors = read_colors(model, report, element, *color, p.positions.size());
  p.triangles = read_triangles(model, report, element, prim.indices, p.positions.size());
  return p;
}

// ------------------------------------------------------------------------------------------
// Stage 3c: materials and textures

/// A number from an extension object (tinygltf Value), or `fallback` when absent.
double extension_number(const Report& report, const std::string& element,
                        const tinygltf::ExtensionMap& extensions, const char* extension,
                        const char* key, double fallback) {
  auto it = extensions.find(extension);
  if (it == extensions.end() || !it->second.IsObject() || !it->second.Has(key)) return fallback;
  const tinygltf::Value& v = it->second.Get(key);
  if (!v.IsNumber()) report.error(element, std::string(extension) + "." + key + " is not a number");
  return v.GetNumberAsDouble();
}

double checked_factor(const Report& report, const std::string& element, const char* what, double v,
                      double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi)
    report.error(element, std::string(what) + " " + num(v) + " is not in [" + num(lo) + ", " +
                              num(hi) + "]");
  return v;
}

Color checked_color(const Report& report, const std::string& element, const char* what,
                    const std::vector<double>& v, size_t size, double hi) {
  if (v.size() != size)
    report.error(element, std::string(what) + " must have " + std::to_string(size) + " numbers");
  for (double c : v) checked_factor(report, element, what, c, 0, hi);
  return {float(v[0]), float(v[1]), float(v[2])};
}

/// KHR_texture_transform of a texture reference (identity without it).
UvTransform uv_transform(const tinygltf::ExtensionMap& extensions, const Report& report,
                         const std::string& element) {
  UvTransform t;
  auto it = extensions.find("KHR_texture_transform");
  if (it == extensions.end() || !it->second.IsObject()) return t;
  const tinygltf::Value& v = it->second;
  auto pair = [&](const char* key, double fallback) -> std::array<double, 2> {
    if (!v.Has(key)) return {fallback, fallback};
    const tinygltf::Value& a = v.Get(key);
    if (!a.IsArray() || a.ArrayLen() != 2 || !a.Get(0).IsNumber() || !a.Get(1).IsNumber())
      report.error(element, std::string("KHR_texture_transform.") + key + " must be 2 numbers");
    return {a.Get(0).GetNumberAsDouble(), a.Get(1).GetNumberAsDouble()};
  };
  const auto offset = pair("offset", 0), scale = pair("scale", 1);
  double rotation = 0;
  if (v.Has("rotation")) {
    if (!v.Get("rotation").IsNumber())
      report.error(element, "KHR_texture_transform.rotation is not a number");
    rotation = v.Get("rotation").GetNumberAsDouble();
  }
  for (double x : {offset[0], offset[1], scale[0], scale[1], rotation})
    if (!std::isfinite(x)) report.error(element, "KHR_texture_transform has a non-finite number");
  const double c = std::cos(rotation), s = std::sin(rotation);
  // translation x rotation x scale, as the extension defines it
  t = {{float(c * scale[0]), float(s * scale[1]), float(offset[0]), float(-s * scale[0]),
        float(c * scale[1]), float(offset[1])}};
  return t;
}

MaterialKind classify(double transmission, double metallic, double roughness) {
  if (transmission > 0 && roughness == 0) return MaterialKind::Dielectric;
  if (metallic == 1 && roughness == 0) return MaterialKind::Mirror;
  if (metallic == 0 && roughness == 1 && transmission == 0) return MaterialKind::Lambertian;
  return MaterialKind::Glossy;
}

float srgb_to_linear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

/// RGB texels of a decoded image (8- or 16-bit, 1-4 channels), converted from sRGB to linear
/// when `srgb` (colour textures; data textures such as metallic-roughness are linear).
std::vector<Color> linear_texels(const tinygltf::Image& im, const Report& report,
                                 const std::string& element, bool srgb) {
  if (im.component < 1 || im.component > 4 || (im.bits != 8 && im.bits != 16))
    report.error(element, "has " + std::to_string(im.component) + " channels of " +
                              std::to_string(im.bits) + " bits; expected 1-4 of 8 or 16");
  size_t pixels = size_t(im.width) * size_t(im.height), channels = size_t(im.component);
  size_t bytes = size_t(im.bits / 8);
  if (im.image.size() != pixels * channels * bytes)
    report.error(element, "decoded data has " + std::to_string(im.image.size()) +
                              " bytes, expected " + std::to_string(pixels * channels * bytes));
  std::array<float, 256> lut;
  for (int i = 0; i < 256; ++i)
    lut[size_t(i)] = srgb ? srgb_to_linear(float(i) / 255.0f) : float(i) / 255.0f;
  auto channel = [&](size_t pixel, size_t c) {
    size_t at = (pixel * channels + (channels >= 3 ? c : 0)) * bytes;  // grey: channel 0
    if (bytes == 1) return lut[im.image[at]];
    uint16_t v;
    std::memcpy(&v, &im.image[at], 2);
    return srgb ? srgb_to_linear(float(v) / 65535.0f) : float(v) / 65535.0f;
  };
  std::vector<Color> texels(pixels);
  for (size_t i = 0; i < pixels; ++i) texels[i] = {channel(i, 0), channel(i, 1), channel(i, 2)};
  return texels;
}

Texture decode_texture(const tinygltf::Model& model, const Report& report,
                       const std::string& material, int index, bool srgb, const char* role) {
  if (index < 0 || size_t(index) >= model.textures.size())
    report.error(material, std::string(role) + " " + std::to_string(index) +
                               " does not exist (the file has " +
                               std::to_string(model.textures.size()) + " textures)");
  const tinygltf::Texture& tex = model.textures[size_t(index)];
  if (tex.source < 0 || size_t(tex.source) >= model.images.size())
    report.error("texture " + std::to_string(index),
                 "source image " + std::to_string(tex.source) + " does not exist");
  const tinygltf::Image& im = model.images[size_t(tex.source)];
  bool external = !im.uri.empty() && im.uri.rfind("data:", 0) != 0;
  std::string element = named("image", size_t(tex.source), external ? im.uri : im.name);
  if (im.image.empty() || im.width < 1 || im.height < 1)
    report.error(element, external ? "the file could not be read or decoded"
                                   : "the image data could not be decoded");
  Texture t;
  t.name = im.name.empty() ? (external ? im.uri : "image " + std::to_string(tex.source)) : im.name;
  t.width = im.width;
  t.height = im.height;
  t.texels = linear_texels(im, report, element, srgb);
  return t;
}

// ------------------------------------------------------------------------------------------
// Stage 3d: transforms, cameras, lights

Mat4 node_transform(const tinygltf::Node& node, Report& report, const std::string& element) {
  auto check = [&](const std::vector<double>& v, size_t n, const char* what) {
    if (!v.empty() && v.size() != n)
      report.error(element, std::string(what) + " must have " + std::to_string(n) + " numbers");
    for (double x : v)
      if (!std::isfinite(x)) report.error(element, std::string(what) + " has a non-finite number");
  };
  check(node.matrix, 16, "matrix");
  if (!node.matrix.empty()) {
    Mat4 m;
    for (int i = 0; i < 16; ++i) m.m[i] = node.matrix[size_t(i)];
    if (std::fabs(m.at(3, 0)) + std::fabs(m.at(3, 1)) + std::fabs(m.at(3, 2)) > 1e-6 ||
        std::fabs(m.at(3, 3) - 1) > 1e-6)
      report.error(element, "matrix is not affine (its last row must be 0 0 0 1)");
    return m;
  }
  check(node.translation, 3, "translation");
  check(node.rotation, 4, "rotation");
  check(node.scale, 3, "scale");
  double t[3] = {0, 0, 0}, s[3] = {1, 1, 1}, q[4] = {0, 0, 0, 1};
  for (size_t i = 0; i < node.translation.size(); ++i) t[i] = node.translation[i];
  for (size_t i = 0; i < node.scale.size(); ++i) s[i] = node.scale[i];
  if (!node.rotation.empty()) {
    double len =
        std::sqrt(node.rotation[0] * node.rotation[0] + node.rotation[1] * node.rotation[1] +
                  node.rotation[2] * node.rotation[2] + node.rotation[3] * node.rotation[3]);
    if (len == 0) report.error(element, "rotation quaternion is zero");
    if (std::fabs(len - 1) > 1e-5)
      report.warn(element, "rotation quaternion has length " + num(len) +
                               ", not 1 (glTF requires unit quaternions); it is normalised");
    for (int i = 0; i < 4; ++i) q[i] = node.rotation[size_t(i)] / len;
  }
  return trs(t, q, s);
}

/// Unit vector of `v`, or nullopt if it has no direction.
std::optional<Vec3> direction(Vec3 v) {
  float len = length(v);
  if (!std::isfinite(len) || len < 1e-12f) return std::nullopt;
  return v / len;
}

Camera make_camera(const tinygltf::Camera& cam, int camera_index, const tinygltf::Node& node,
                   const Mat4& world, const Report& report, const std::string& element) {
  const tinygltf::PerspectiveCamera& p = cam.perspective;
  checked_factor(report, element, "camera yfov", p.yfov, 1e-6, kPi - 1e-6);
  if (!std::isfinite(p.aspectRatio) || p.aspectRatio < 0)
    report.error(element, "camera aspectRatio " + num(p.aspectRatio) + " is not positive");
  std::optional<Vec3> forward = direction(world.vector({0, 0, -1}));
  if (!forward) report.error(element, "camera transform is singular");
  Vec3 x = world.vector({1, 0, 0}), y = world.vector({0, 1, 0});
  std::optional<Vec3> right = direction(x - dot(x, *forward) * *forward);
  if (!right) report.error(element, "camera transform is singular");
  std::optional<Vec3> up = direction(y - dot(y, *forward) * *forward - dot(y, *right) * *right);
  if (!up) report.error(element, "camera transform is singular");
  Camera c;
  c.name = node.name.empty() ? "camera " + std::to_string(camera_index) : node.name;
  c.position = to_float(world.point_d({0, 0, 0}));  // (moved to render space later)
  c.right = *right;
  c.up = *up;
  c.forward = *forward;
  c.yfov = float(p.yfov);
  c.aspect = float(p.aspectRatio);
  c.gltf_camera = camera_index;
  return c;
}

/// The light a node references through KHR_lights_punctual, if any.
std::optional<int> node_light(const tinygltf::Node& node, const Report& report,
                              const std::string& element) {
  auto it = node.extensions.find("KHR_lights_punctual");
  if (it == node.extensions.end()) return std::nullopt;
  const tinygltf::Value& ext = it->second;
  if (!ext.IsObject() || !ext.Has("light") || !ext.Get("light").IsNumber())
    report.error(element, "KHR_lights_punctual.light is missing or not a number");
  double light = ext.Get("light").GetNumberAsDouble();
  if (light < 0 || light != std::floor(light))
    report.error(element, "KHR_lights_punctual.light " + num(light) + " is not an index");
  return int(light);
}

std::optional<PunctualLight> make_light(const tinygltf::Light& l, int index, const Mat4& world,
                                        Report& report) {
  std::string element = named("light", size_t(index), l.name);
  Color color(1.0f);
  if (!l.color.empty()) color = checked_color(report, element, "color", l.color, 3, 1e30);
  checked_factor(report, element, "intensity", l.intensity, 0, 1e30);
  PunctualLight light;
  light.name = l.name.empty() ? "light " + std::to_string(index) : l.name;
  light.gltf_light = index;
  light.intensity = color * float(l.intensity);
  if (is_black(light.intensity)) {
    report.warn(element, "has zero power (color x intensity = 0); the light is skipped");
    return std::nullopt;
  }
  light.kind = l.type == "spot"          ? PunctualKind::Spot
               : l.type == "directional" ? PunctualKind::Directional
                                         : PunctualKind::Point;
  light.position = to_float(world.point_d({0, 0, 0}));  // (moved to render space later)
  std::optional<Vec3> dir = direction(world.vector({0, 0, -1}));
  if (!dir && light.kind != PunctualKind::Point)
    report.error(element, "the node's transform is singular, so the light has no direction");
  if (dir) light.direction = *dir;
  if (light.kind == PunctualKind::Spot) {
    double inner = l.spot.innerConeAngle, outer = l.spot.outerConeAngle;
    checked_factor(report, element, "spot.outerConeAngle", outer, 1e-6, kPi / 2);
    checked_factor(report, element, "spot.innerConeAngle", inner, 0, outer);
    if (inner == outer) inner = outer * (1 - 1e-6);
    light.inner_cone = float(inner);
    light.outer_cone = float(outer);
  }
  return light;
}

// ------------------------------------------------------------------------------------------
// Stage 3e: the scene walk

using DVec3 = Vec3d;
double dlength(DVec3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
DVec3 dcross(DVec3 a, DVec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// The affine map in double, so that collinear points stay collinear to ~1e-16.
DVec3 apply(const Mat4& m, Vec3 p) { return m.point_d(p); }

/// The render-space origin (docs/scene-conventions.md, "Render space"): the centre of the
/// world bounds of everything placed (vertices, cameras, point and spot lights), rounded to a
/// multiple of a power-of-two grid of at least 8 times the scene's size. A scene within a few
/// sizes of the world origin keeps origin 0 (its floats unchanged); one far away is moved
/// next to it, so that its coordinates keep the precision they have in the file.
DVec3 render_origin(const std::vector<DVec3>& points) {
  if (points.empty()) return {};
  DVec3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
  for (const DVec3& q : points) {
    lo = {std::min(lo.x, q.x), std::min(lo.y, q.y), std::min(lo.z, q.z)};
    hi = {std::max(hi.x, q.x), std::max(hi.y, q.y), std::max(hi.z, q.z)};
  }
  const double size = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-30});
  const double grid = 8 * std::exp2(std::ceil(std::log2(size)));
  auto snap = [&](double a, double b) { return grid * std::round(0.5 * (a + b) / grid); };
  return {snap(lo.x, hi.x), snap(lo.y, hi.y), snap(lo.z, hi.z)};
}

/// Twice-area threshold for "zero area", relative to the square of the primitive's size.
constexpr double kDegenerateRelative = 1e-12;

/// Member `key` of baked light entry `element` (scenes/bake_writer.cpp) as an array of numbers,
/// empty when absent.
std::vector<double> baked_numbers(const Report& report, const std::string& element,
                                  const tinygltf::Value& o, const char* key) {
  std::vector<double> out;
  if (!o.Has(key)) return out;
  const tinygltf::Value& v = o.Get(key);
  if (!v.IsArray()) report.error(element, std::string(key) + " is not an array of numbers");
  for (int k = 0; k < int(v.ArrayLen()); ++k) {
    if (!v.Get(k).IsNumber())
      report.error(element, std::string(key) + " is not an array of numbers");
    out.push_back(v.Get(k).GetNumberAsDouble());
  }
  return out;
}

/// Member `key` of baked light entry `element` as a number, `fallback` when absent.
double baked_number(const Report& report, const std::string& element, const tinygltf::Value& o,
                    const char* key, double fallback) {
  if (!o.Has(key)) return fallback;
  if (!o.Get(key).IsNumber()) report.error(element, std::string(key) + " is not a number");
  return o.Get(key).GetNumberAsDouble();
}

/// The KHR_lights_punctual light of baked light entry e (named by the entry's name, else its
/// light's).
tinygltf::Light baked_light(const Report& report, const std::string& element,
                            const tinygltf::Value& e) {
  const tinygltf::Value& v = e.Get("light");
  tinygltf::Light l;
  if (v.Has("name") && v.Get("name").IsString()) l.name = v.Get("name").Get<std::string>();
  if (e.Has("name") && e.Get("name").IsString()) l.name = e.Get("name").Get<std::string>();
  l.type = v.Has("type") && v.Get("type").IsString() ? v.Get("type").Get<std::string>() : "";
  if (l.type != "point" && l.type != "spot" && l.type != "directional")
    report.error(element, "light type " + quote(l.type) + " is not point, spot or directional");
  l.intensity = baked_number(report, element, v, "intensity", 1);
  l.color = baked_numbers(report, element, v, "color");
  if (v.Has("spot")) {
    l.spot.innerConeAngle = baked_number(report, element, v.Get("spot"), "innerConeAngle", 0);
    l.spot.outerConeAngle = baked_number(report, element, v.Get("spot"), "outerConeAngle", kPi / 4);
  }
  return l;
}

class SceneBuilder {
 public:
  SceneBuilder(const tinygltf::Model& model, Report& report)
      : model_(model), report_(report), meshes_(model.meshes.size()) {}

  SceneData build() {
    scene_.source = report_.file();
    convert_materials();
    const tinygltf::Scene& s = default_scene();
    std::vector<char> on_path(model_.nodes.size(), 0);
    for (int node : s.nodes) visit(node, Mat4(), on_path, "scene " + std::to_string(scene_index_));
    add_baked_lights(s);
    if (default_material_ >= 0) {
      Material m;
      m.name = "default";
      scene_.materials.push_back(m);
    }
    const auto first_derived = uint32_t(scene_.materials.size());
    scene_.materials.insert(scene_.materials.end(), derived_.begin(), derived_.end());
    for (Triangle& t : scene_.triangles)
      if (t.material >= kDerived) t.material = t.material - kDerived + first_derived;
    if (scene_.cameras.empty())
      report_.error("no camera", "the default scene has no perspective camera node");
    drop_coincident_triangles();
    place_in_render_space();
    scene_.background = background(s);
    return std::move(scene_);
  }

 private:
  const tinygltf::Scene& default_scene() {
    if (model_.scenes.empty()) report_.error("scenes", "the file defines no scene");
    scene_index_ = model_.defaultScene < 0 ? 0 : model_.defaultScene;
    if (size_t(scene_index_) >= model_.scenes.size())
      report_.error("scene", "default scene " + std::to_string(scene_index_) +
                                 " does not exist (the file has " +
                                 std::to_string(model_.scenes.size()) + " scenes)");
    return model_.scenes[size_t(scene_index_)];
  }

  /// The punctual lights a lightmap-mode `caustic bake` took out of the file because its
  /// lightmaps hold their light (scene extras.caustic_baked_lights: per light its node's name,
  /// translation and rotation and its KHR_lights_punctual object; scenes/bake_writer.cpp):
  /// lights again, so that the baked file renders as its source.
  void add_baked_lights(const tinygltf::Scene& s) {
    if (!s.extras.IsObject() || !s.extras.Has("caustic_baked_lights")) return;
    const tinygltf::Value& list = s.extras.Get("caustic_baked_lights");
    const std::string where =
        "scene " + std::to_string(scene_index_) + " extras.caustic_baked_lights";
    if (!list.IsArray()) report_.error(where, "must be an array");
    for (int i = 0; i < int(list.ArrayLen()); ++i) {
      const std::string element = where + "[" + std::to_string(i) + "]";
      const tinygltf::Value& e = list.Get(i);
      if (!e.IsObject() || !e.Has("light") || !e.Get("light").IsObject())
        report_.error(element, "needs a \"light\" object");
      tinygltf::Node node;
      node.translation = baked_numbers(report_, element, e, "translation");
      node.rotation = baked_numbers(report_, element, e, "rotation");
      const tinygltf::Light l = baked_light(report_, element, e);
      const Mat4 world = node_transform(node, report_, element);
      if (auto light = make_light(l, i, world, report_)) {
        light->gltf_light = -1;
        scene_.lights.push_back(*light);
        if (light->kind != PunctualKind::Directional)
          placed_.push_back(
              {Placed::Light, scene_.lights.size() - 1, world.point_d({0, 0, 0}), element});
      }
    }
  }

  Color background(const tinygltf::Scene& s) const {
    if (!s.extras.IsObject() || !s.extras.Has("background")) return Color(0.0f);
    const tinygltf::Value& v = s.extras.Get("background");
    std::string element = "scene " + std::to_string(scene_index_);
    const char* reason = "extras.background must be [r, g, b]: 3 finite non-negative numbers";
    if (!v.IsArray() || v.ArrayLen() != 3) report_.error(element, reason);
    Color c;
    for (int i = 0; i < 3; ++i) {
      const tinygltf::Value& x = v.Get(i);
      if (!x.IsNumber() || !std::isfinite(x.GetNumberAsDouble()) || x.GetNumberAsDouble() < 0)
        report_.error(element, reason);
      c[i] = float(x.GetNumberAsDouble());
    }
    return c;
  }

  void convert_materials() {
    for (size_t i = 0; i < model_.materials.size(); ++i)
      scene_.materials.push_back(convert_material(i));
  }

  Material convert_material(size_t index) {
    const tinygltf::Material& g = model_.materials[index];
    const tinygltf::PbrMetallicRoughness& pbr = g.pbrMetallicRoughness;
    std::string element = named("material", index, g.name);
    Material m;
    m.name = g.name.empty() ? "material " + std::to_string(index) : g.name;
    m.base_color = checked_color(report_, element, "baseColorFactor", pbr.baseColorFactor, 4, 1);
    m.metallic =
        float(checked_factor(report_, element, "metallicFactor", pbr.metallicFactor, 0, 1));
    m.roughness =
        float(checked_factor(report_, element, "roughnessFactor", pbr.roughnessFactor, 0, 1));
    double transmission =
        checked_factor(report_, element, "KHR_materials_transmission.transmissionFactor",
                       extension_number(report_, element, g.extensions,
                                        "KHR_materials_transmission", "transmissionFactor", 0),
                       0, 1);
    m.ior = float(checked_factor(
        report_, element, "KHR_materials_ior.ior",
        extension_number(report_, element, g.extensions, "KHR_materials_ior", "ior", 1.5), 1, 100));
    double strength =
        checked_factor(report_, element, "KHR_materials_emissive_strength.emissiveStrength",
                       extension_number(report_, element, g.extensions,
                                        "KHR_materials_emissive_strength", "emissiveStrength", 1),
                       0, 1e30);
    std::vector<double> emissive =
        g.emissiveFactor.empty() ? std::vector<double>{0, 0, 0} : g.emissiveFactor;
    m.emission =
        checked_color(report_, element, "emissiveFactor", emissive, 3, 1e30) * float(strength);
    m.kind = classify(transmission, m.metallic, m.roughness);
    if (transmission > 0 && m.kind != MaterialKind::Dielectric)
      report_.warn(element,
                   "transmission with roughness > 0 is not supported; the material is "
                   "rendered as opaque glossy");
    if (g.normalTexture.index >= 0) normal_texture(m, g.normalTexture, element);
    if (pbr.baseColorTexture.index >= 0) {
      m.base_color_texture = texture(pbr.baseColorTexture, true, element, "baseColorTexture");
      m.base_color_uv = uv_transform(pbr.baseColorTexture.extensions, report_, element);
    }
    if (pbr.metallicRoughnessTexture.index >= 0) metallic_roughness(m, pbr, element);
    if (g.emissiveTexture.index >= 0 && m.is_emissive()) {
      const int slot = texture(g.emissiveTexture, true, element, "emissiveTexture");
      if (slot >= 0)
        emissive_[index] = {slot, uv_transform(g.emissiveTexture.extensions, report_, element)};
    }
    return m;
  }

  /// metallicRoughnessTexture: G scales the roughness, B the metallic factor. A material whose
  /// texture can make it other than the class of its factors is glossy.
  void metallic_roughness(Material& m, const tinygltf::PbrMetallicRoughness& pbr,
                          const std::string& element) {
    const int slot =
        texture(pbr.metallicRoughnessTexture, false, element, "metallicRoughnessTexture");
    if (slot < 0) return;
    m.metallic_roughness_texture = slot;
    m.metallic_roughness_uv =
        uv_transform(pbr.metallicRoughnessTexture.extensions, report_, element);
    float min_g = 1, min_b = 1;
    for (const Color& t : scene_.textures[size_t(slot)].texels)
      min_g = std::min(min_g, t.y), min_b = std::min(min_b, t.z);
    if ((m.kind == MaterialKind::Lambertian && min_g < 1) ||
        (m.kind == MaterialKind::Mirror && min_b < 1))
      m.kind = MaterialKind::Glossy;
  }

  /// normalTexture (linear): the tangent-space shading normal, its x and y times `scale`.
  void normal_texture(Material& m, const tinygltf::NormalTextureInfo& n,
                      const std::string& element) {
    tinygltf::TextureInfo info;
    info.index = n.index;
    info.texCoord = n.texCoord;
    info.extensions = n.extensions;
    const int slot = texture(info, false, element, "normalTexture");
    if (slot < 0) return;
    if (!std::isfinite(n.scale)) report_.error(element, "normalTexture.scale is not finite");
    m.normal_texture = slot;
    m.normal_uv = uv_transform(n.extensions, report_, element);
    m.normal_scale = float(n.scale);
  }

  /// The scene texture of a texture reference (decoded once per glTF texture and colour
  /// space), or -1 with a warning when it reads other coordinates than TEXCOORD_0.
  int texture(const tinygltf::TextureInfo& info, bool srgb, const std::string& element,
              const char* role) {
    int texcoord = info.texCoord;
    if (auto t = info.extensions.find("KHR_texture_transform");
        t != info.extensions.end() && t->second.IsObject() && t->second.Has("texCoord") &&
        t->second.Get("texCoord").IsNumber())
      texcoord = t->second.Get("texCoord").GetNumberAsInt();
    if (texcoord != 0) {
      report_.warn(element, std::string(role) + " uses TEXCOORD_" + std::to_string(texcoord) +
                                "; only TEXCOORD_0 is supported, so the texture is ignored");
      return -1;
    }
    const auto key = std::make_pair(info.index, srgb);
    auto it = texture_slots_.find(key);
    if (it != texture_slots_.end()) return it->second;
    warn_unsupported_wrap(info.index);
    scene_.textures.push_back(decode_texture(model_, report_, element, info.index, srgb, role));
    int slot = int(scene_.textures.size() - 1);
    texture_slots_[key] = slot;
    return slot;
  }

  /// The material of one triangle: its own, or, for a material with an emissive texture, a
  /// copy emitting the texture's mean over the triangle (its power right, the detail within
  /// the triangle lost), numbered after the file's materials (see build()).
  uint32_t emissive_texture_material(uint32_t material, uint32_t base,
                                     const std::array<uint32_t, 3>& v, bool has_uvs) {
    auto it = emissive_.find(int(material));
    if (it == emissive_.end() || !has_uvs) return material;
    const Texture& tex = scene_.textures[size_t(it->second.texture)];
    const Vec2 a = scene_.uvs[base + v[0]], b = scene_.uvs[base + v[1]],
               c = scene_.uvs[base + v[2]];
    Color sum;
    int n = 0;
    constexpr int kSteps = 6;  // points of a triangular grid, interior and edges
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; i + j <= kSteps; ++j, ++n) {
        const float u = float(i) / kSteps, w = float(j) / kSteps;
        const Vec2 p{a.x + u * (b.x - a.x) + w * (c.x - a.x),
                     a.y + u * (b.y - a.y) + w * (c.y - a.y)};
        sum += tex.lookup(it->second.uv.point(p));
      }
    Material m = scene_.materials[material];
    m.emission = m.emission * (sum / float(n));
    m.source = int(material);
    derived_.push_back(m);
    return kDerived + uint32_t(derived_.size() - 1);
  }

  void warn_unsupported_wrap(int texture) {
    if (texture < 0 || size_t(texture) >= model_.textures.size()) return;
    int sampler = model_.textures[size_t(texture)].sampler;
    if (sampler < 0 || size_t(sampler) >= model_.samplers.size()) return;
    const tinygltf::Sampler& s = model_.samplers[size_t(sampler)];
    if (s.wrapS != TINYGLTF_TEXTURE_WRAP_REPEAT || s.wrapT != TINYGLTF_TEXTURE_WRAP_REPEAT)
      report_.warn("texture " + std::to_string(texture),
                   "sampler " + std::to_string(sampler) +
                       " asks for clamped or mirrored wrapping; repeat is used");
  }

  void visit(int index, const Mat4& parent, std::vector<char>& on_path, const std::string& from) {
    if (index < 0 || size_t(index) >= model_.nodes.size())
      report_.error(from, "node " + std::to_string(index) + " does not exist (the file has " +
                              std::to_string(model_.nodes.size()) + " nodes)");
    std::string element = named("node", size_t(index), model_.nodes[size_t(index)].name);
    if (on_path[size_t(index)]) report_.error(element, "is its own ancestor (a cycle of children)");
    on_path[size_t(index)] = 1;
    const tinygltf::Node& node = model_.nodes[size_t(index)];
    Mat4 world = parent * node_transform(node, report_, element);
    if (node.skin >= 0) report_.warn(element, "skinning is not supported; the bind pose is used");
    if (node.mesh >= 0) add_mesh(node.mesh, world, element, index);
    if (node.camera >= 0) add_camera(node, world, element);
    if (std::optional<int> light = node_light(node, report_, element))
      add_light(*light, world, element);
    for (int child : node.children) visit(child, world, on_path, element);
    on_path[size_t(index)] = 0;
  }

  const std::vector<LocalPrimitive>& mesh(int index) {
    std::optional<std::vector<LocalPrimitive>>& slot = meshes_[size_t(index)];
    if (!slot) {
      slot.emplace();
      const tinygltf::Mesh& m = model_.meshes[size_t(index)];
      for (size_t p = 0; p < m.primitives.size(); ++p)
        if (auto prim = decode_primitive(model_, report_, index, int(p)))
          slot->push_back(std::move(*prim));
    }
    return *slot;
  }

  void add_mesh(int index, const Mat4& world, const std::string& node, int node_index) {
    if (size_t(index) >= model_.meshes.size())
      report_.error(node, "mesh " + std::to_string(index) + " does not exist (the file has " +
                              std::to_string(model_.meshes.size()) + " meshes)");
    MeshInstance instance;
    instance.node = node_index;
    instance.gltf_mesh = index;
    instance.name = !model_.nodes[size_t(node_index)].name.empty()
                        ? model_.nodes[size_t(node_index)].name
                    : !model_.meshes[size_t(index)].name.empty() ? model_.meshes[size_t(index)].name
                                                                 : "mesh " + std::to_string(index);
    scene_.meshes.push_back(instance);
    for (const LocalPrimitive& p : mesh(index)) add_primitive(p, world, node);
  }

  uint32_t material_slot(int material) {
    if (material >= 0) return uint32_t(material);
    default_material_ = int(model_.materials.size());
    return uint32_t(default_material_);
  }

  /// World-space normals, or none (with a warning) if the transform destroys any of them.
  std::vector<Vec3> world_normals(const LocalPrimitive& p, const Mat4& world,
                                  const std::string& element) {
    if (p.normals.empty()) return {};
    Mat4 n = normal_matrix(world);
    float sign = determinant3(world) < 0 ? -1.0f : 1.0f;  // normal_matrix is det x inverse^T
    std::vector<Vec3> normals(p.normals.size());
    for (size_t i = 0; i < normals.size(); ++i) {
      std::optional<Vec3> d = direction(n.vector(p.normals[i]) * sign);
      if (!d) {
        report_.warn(element, "the node transform is singular for NORMAL of vertex " +
                                  std::to_string(i) + "; geometric normals are used");
        return {};
      }
      normals[i] = *d;
    }
    return normals;
  }

  std::vector<DVec3> world_positions(const LocalPrimitive& p, const Mat4& world,
                                     const std::string& element) const {
    std::vector<DVec3> out(p.positions.size());
    for (size_t i = 0; i < out.size(); ++i) {
      out[i] = apply(world, p.positions[i]);
      if (!std::isfinite(out[i].x) || !std::isfinite(out[i].y) || !std::isfinite(out[i].z) ||
          std::fabs(out[i].x) > 1e37 || std::fabs(out[i].y) > 1e37 || std::fabs(out[i].z) > 1e37)
        report_.error(element, "POSITION of vertex " + std::to_string(i) +
                                   " is not finite after the node transform");
    }
    return out;
  }

  static double size_squared(const std::vector<DVec3>& points) {
    DVec3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    for (const DVec3& q : points) {
      lo = {std::min(lo.x, q.x), std::min(lo.y, q.y), std::min(lo.z, q.z)};
      hi = {std::max(hi.x, q.x), std::max(hi.y, q.y), std::max(hi.z, q.z)};
    }
    double d = dlength(hi - lo);
    return d * d;
  }

  void add_primitive(const LocalPrimitive& p, const Mat4& world, const std::string& node) {
    std::string element = primitive_element(p.mesh, p.primitive) + " in " + node;
    std::vector<DVec3> positions = world_positions(p, world, element);
    std::vector<Vec3> normals = world_normals(p, world, element);
    if (scene_.positions.size() + positions.size() > UINT32_MAX)
      report_.error(element, "the scene has more than 2^32 vertices");
    auto base = uint32_t(scene_.positions.size());
    for (size_t i = 0; i < positions.size(); ++i) {
      scene_.positions.emplace_back();  // set in place_in_render_space()
      world_.push_back(positions[i]);
      scene_.normals.push_back(normals.empty() ? Vec3() : normals[i]);
      scene_.uvs.push_back(p.uvs.empty() ? Vec2() : p.uvs[i]);
    }
    if (!p.uv1s.empty() ||
        !scene_.uv1s.empty()) {  // once one primitive has TEXCOORD_1, all vertices do
      scene_.uv1s.resize(base);
      for (size_t i = 0; i < positions.size(); ++i)
        scene_.uv1s.push_back(p.uv1s.empty() ? Vec2() : p.uv1s[i]);
    }
    append_colors(p, base, positions.size());
    bool flip = determinant3(world) < 0;
    double threshold = kDegenerateRelative * size_squared(positions);
    uint32_t material = material_slot(p.material);
    size_t skipped = 0;
    for (std::array<uint32_t, 3> v : p.triangles) {
      if (flip) std::swap(v[1], v[2]);
      DVec3 c = dcross(positions[v[1]] - positions[v[0]], positions[v[2]] - positions[v[0]]);
      if (!(dlength(c) > threshold)) {
        ++skipped;
        continue;
      }
      scene_.triangles.push_back({{base + v[0], base + v[1], base + v[2]},
                                  emissive_texture_material(material, base, v, !p.uvs.empty()),
                                  !normals.empty(),
                                  !p.uvs.empty(),
                                  !p.uv1s.empty(),
                                  uint32_t(scene_.meshes.size() - 1),
                                  !p.colors.empty()});
    }
    if (skipped > 0)
      report_.warn(element, std::to_string(skipped) + " zero-area triangle" +
                                (skipped > 1 ? "s" : "") + " of " +
                                std::to_string(p.triangles.size()) + " skipped");
  }

  /// COLOR_0 of a primitive's vertices (white where it has none), once any primitive has some:
  /// as TEXCOORD_1, all vertices have colours or none do.
  void append_colors(const LocalPrimitive& p, uint32_t base, size_t count) {
    if (p.colors.empty() && scene_.colors.empty()) return;
    scene_.colors.resize(base, Color(1.0f));
    for (size_t i = 0; i < count; ++i)
      scene_.colors.push_back(p.colors.empty() ? Color(1.0f) : p.colors[i]);
  }

  void add_camera(const tinygltf::Node& node, const Mat4& world, const std::string& element) {
    if (size_t(node.camera) >= model_.cameras.size())
      report_.error(element, "camera " + std::to_string(node.camera) +
                                 " does not exist (the file has " +
                                 std::to_string(model_.cameras.size()) + " cameras)");
    const tinygltf::Camera& cam = model_.cameras[size_t(node.camera)];
    if (cam.type != "perspective") {
      report_.warn(element, "camera " + std::to_string(node.camera) + " is " + cam.type +
                                "; only perspective cameras are supported, so it is skipped");
      return;
    }
    scene_.cameras.push_back(make_camera(cam, node.camera, node, world, report_, element));
    placed_.push_back(
        {Placed::Camera, scene_.cameras.size() - 1, world.point_d({0, 0, 0}), element});
  }

  void add_light(int index, const Mat4& world, const std::string& element) {
    if (size_t(index) >= model_.lights.size())
      report_.error(element, "KHR_lights_punctual light " + std::to_string(index) +
                                 " does not exist (the file has " +
                                 std::to_string(model_.lights.size()) + " lights)");
    if (auto light = make_light(model_.lights[size_t(index)], index, world, report_)) {
      scene_.lights.push_back(*light);
      if (light->kind != PunctualKind::Directional)
        placed_.push_back(
            {Placed::Light, scene_.lights.size() - 1, world.point_d({0, 0, 0}), element});
    }
  }

  /// Moves everything to render space (render_origin) and checks that every coordinate lies
  /// within kMaxCoordinate of the origin there.
  void place_in_render_space() {
    std::vector<DVec3> all = world_;
    for (const Placed& p : placed_) all.push_back(p.world);
    const DVec3 origin = render_origin(all);
    scene_.origin = origin;
    auto check = [&](DVec3 r, const std::string& what) {
      const double m = std::max({std::fabs(r.x), std::fabs(r.y), std::fabs(r.z)});
      if (!(m <= kMaxCoordinate))
        report_.error(what, "lies " + num(m) + " m from the scene's centre, beyond the limit of " +
                                num(kMaxCoordinate) + " m (docs/scene-conventions.md)");
    };
    for (size_t i = 0; i < world_.size(); ++i) {
      const DVec3 r = world_[i] - origin;
      check(r, "vertex " + std::to_string(i));
      scene_.positions[i] = to_float(r);
    }
    for (const Placed& p : placed_) {
      const DVec3 r = p.world - origin;
      check(r, p.element);
      (p.kind == Placed::Camera ? scene_.cameras[p.index].position
                                : scene_.lights[p.index].position) = to_float(r);
    }
  }

  /// Coincident faces of different materials (two triangles with the same three vertex
  /// positions, in any order) make which material a ray meets depend on its direction, so
  /// methods that trace in opposite directions would disagree. The first one in file order is
  /// kept, with a warning. (Coincident faces of one material are left alone: either answers.)
  void drop_coincident_triangles() {
    using Key = std::array<double, 10>;  // nine coordinates and the material
    struct KeyHash {
      size_t operator()(const Key& k) const {
        size_t h = 0;
        for (double d : k) h = h * 1000003u ^ std::hash<double>()(d);
        return h;
      }
    };
    std::unordered_map<Key, uint32_t, KeyHash> first_material;  // by geometry
    std::vector<Triangle> kept;
    kept.reserve(scene_.triangles.size());
    size_t dropped = 0;
    for (const Triangle& t : scene_.triangles) {
      std::array<DVec3, 3> v = {world_[t.v[0]], world_[t.v[1]], world_[t.v[2]]};
      std::sort(v.begin(), v.end(), [](const DVec3& a, const DVec3& b) {
        return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
      });
      Key k = {v[0].x, v[0].y, v[0].z, v[1].x, v[1].y, v[1].z, v[2].x, v[2].y, v[2].z, 0};
      auto [it, inserted] = first_material.emplace(k, t.material);
      if (!inserted && it->second != t.material) {
        ++dropped;
        continue;
      }
      kept.push_back(t);
    }
    if (dropped == 0) return;
    scene_.triangles = std::move(kept);
    report_.warn("meshes", std::to_string(dropped) + " triangle" + (dropped > 1 ? "s" : "") +
                               " coincide with earlier ones of another material (the same three "
                               "vertices) and are ignored: which of two coincident faces a ray "
                               "meets is ill-posed");
  }

  /// A camera or a punctual light, with its world position in double.
  struct Placed {
    enum Kind { Camera, Light } kind;
    size_t index;
    DVec3 world;
    std::string element;
  };

  const tinygltf::Model& model_;
  Report& report_;
  SceneData scene_;
  std::vector<DVec3> world_;  // vertex positions in world space, by SceneData index
  std::vector<Placed> placed_;
  int scene_index_ = 0;
  int default_material_ = -1;
  std::map<std::pair<int, bool>, int> texture_slots_;  // (glTF texture, sRGB) -> slot
  struct EmissiveTexture {
    int texture;
    UvTransform uv;
  };
  std::map<int, EmissiveTexture> emissive_;       // by glTF material
  static constexpr uint32_t kDerived = 1u << 29;  // provisional numbers of derived materials
  std::vector<Material> derived_;
  std::vector<std::optional<std::vector<LocalPrimitive>>> meshes_;  // decoded once each
};

}  // namespace

SceneData load_gltf(const std::string& path) {
  Report report(path);
  Bytes bytes = read_file(report);
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::optional<GlbChunks> glb = is_glb(bytes) ? glb_chunks(bytes) : std::nullopt;
  Json doc = glb ? Json::parse(glb->json, nullptr, false)
                 : Json::parse(bytes.begin(), bytes.end(), nullptr, false);
  bool json_valid = !doc.is_discarded() && (glb.has_value() || !is_glb(bytes));
  if (json_valid) check_json(report, doc, dir, glb);
  if (json_valid) warn_optional_extensions(report, doc);
  tinygltf::Model model = parse_with_tinygltf(report, bytes, dir, json_valid);
  SceneData scene = SceneBuilder(model, report).build();
  report.print_warnings();
  return scene;
}

}  // namespace caustic
