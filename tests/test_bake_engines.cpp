// Baked scenes in the tools users already run: every `caustic bake` output (both modes, the
// shipped scenes) passes the Khronos glTF Validator with no error, no warning and no unused
// object; three.js (GLTFLoader, in headless Chromium) shows the baked diffuse Cornell box as
// `caustic render --method lightmap` renders it, up to a stated tolerance.
// Needs node, the npm packages of tests/js (gltf-validator, three) and chromium, which
// scripts/install-deps.sh installs: without them these tests fail, they are not skipped.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::run_caustic;

const fs::path kJs = fs::path(CAUSTIC_SOURCE_DIR) / "tests/js";

/// Runs a shell command; returns its exit status and what it printed (stdout and stderr).
std::pair<int, std::string> shell(const std::string& command) {
  std::string out;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return {-1, "popen failed"};
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string quoted(const fs::path& p) {
  std::string q = "'";  // appended, not "'" + ...: GCC 12 warns falsely (-Wrestrict) on that
  q += p.string();
  q += '\'';
  return q;
}

struct Validation {
  int errors = -1, warnings = -1, infos = -1;
  std::string text;  // the validator's report
};

Validation validate(const fs::path& gltf) {
  const auto [status, out] = shell("node " + quoted(kJs / "validate.mjs") + " " + quoted(gltf));
  Validation v;
  v.text = out;
  std::smatch m;
  static const std::regex kCounts(R"((\d+) errors, (\d+) warnings, (\d+) infos)");
  if (status == 0 && std::regex_search(out, m, kCounts)) {
    v.errors = std::stoi(m[1]);
    v.warnings = std::stoi(m[2]);
    v.infos = std::stoi(m[3]);
  }
  return v;
}

/// The diffuse Cornell box with its ceiling panel dark and a point light (KHR_lights_punctual)
/// under the ceiling instead, written into `dir`: a scene whose light engines would also light
/// the baked materials with, were it left in the baked file.
fs::path point_lit_box(const fs::path& dir) {
  const fs::path src = fs::path(CAUSTIC_SOURCE_DIR) / "scenes/cornell-diffuse";
  fs::copy_file(src / "cornell-diffuse.bin", dir / "cornell-diffuse.bin",
                fs::copy_options::overwrite_existing);
  nlohmann::json doc = nlohmann::json::parse(test::slurp(src / "cornell-diffuse.gltf"));
  for (auto& m : doc["materials"])
    if (m["name"] == "light") m.erase("emissiveFactor"), m.erase("extensions");
  doc["extensionsUsed"] = {"KHR_lights_punctual"};
  doc["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"type", "point"}, {"intensity", 2.0}, {"color", {1, 0.9, 0.8}}, {"name", "bulb"}}};
  doc["nodes"].push_back({{"name", "bulb"},
                          {"translation", {0, 1.7, 0}},
                          {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  doc["scenes"][doc.value("scene", 0)]["nodes"].push_back(doc["nodes"].size() - 1);
  const fs::path out = dir / "point-lit.gltf";
  std::ofstream(out) << doc.dump();
  return out;
}

TEST(BakeEngines, TestDependenciesAreInstalled) {
  EXPECT_TRUE(fs::exists(kJs / "node_modules/gltf-validator/package.json"))
      << "run scripts/install-deps.sh (npm packages of tests/js)";
  EXPECT_TRUE(fs::exists(kJs / "node_modules/three/build/three.module.js"))
      << "run scripts/install-deps.sh (npm packages of tests/js)";
  EXPECT_EQ(shell("node --version").first, 0) << "node is missing (scripts/install-deps.sh)";
  EXPECT_EQ(shell("chromium --version").first, 0) << "chromium is missing";
}

TEST(BakeEngines, ValidatorFindsNothingWrongInEveryBake) {
  // The validator itself: a file with the faults the old writer had is caught.
  test::TempDir dir("caustic-validate");
  {
    std::ofstream bad(dir.path() / "bad.gltf");
    bad << R"({"asset":{"version":"2.0"},"cameras":[{"type":"perspective",)"
        << R"("perspective":{"yfov":0.8,"znear":0.1,"zfar":0}}],"nodes":[{"camera":0},{}],)"
        << R"("scenes":[{"nodes":[0,1]}],"scene":0})";
  }
  const Validation bad = validate(dir.path() / "bad.gltf");
  ASSERT_GE(bad.errors, 1) << bad.text;
  // The shipped scenes (diffuse walls, glass, mirrors, glossy plates), Blender's export
  // (textures in the binary chunk, a texture transform, vertex colours, an emissive texture),
  // Blender's normal-mapped plane (the output needs TANGENT) and the box lit by a point light.
  const std::string point_lit = point_lit_box(dir.path()).string();
  for (const std::string& src :
       {std::string("scenes/cornell-diffuse/cornell-diffuse.gltf"),
        std::string("scenes/cornell-box/cornell-box.gltf"),
        std::string("scenes/glossy/glossy.gltf"), std::string("scenes/foreign/blender.glb"),
        std::string("scenes/foreign/blender-normal.glb"), point_lit})
    for (const char* mode : {"lightmap", "unlit"}) {
      const std::string scene = fs::path(src).stem().string();
      const fs::path out = dir.path() / (scene + "-" + mode + ".gltf");
      auto r = run_caustic({"bake", src, "-o", out.string(), "--bake-mode", mode, "--photons",
                            "50k", "--lightmap-texels", "8k", "-q"},
                           dir.path());
      ASSERT_EQ(r.status, 0) << r.err;
      const Validation v = validate(out);
      EXPECT_EQ(v.errors, 0) << scene << " " << mode << "\n" << v.text;
      EXPECT_EQ(v.warnings, 0) << scene << " " << mode << "\n" << v.text;
      // Nothing is left unused: no mesh, node, material, accessor or image of the source. The
      // validator does not read MOZ_lightmap, so in lightmap mode it takes the lightmap
      // textures and the coordinates they read for unused: those infos alone are expected.
      std::istringstream lines(v.text);
      for (std::string line; std::getline(lines, line);) {
        if (line.find("UNUSED_OBJECT") == std::string::npos) continue;
        const bool moz = std::string(mode) == "lightmap" &&
                         (line.find("/textures/") != std::string::npos ||
                          line.find("/attributes/TEXCOORD_") != std::string::npos);
        EXPECT_TRUE(moz) << scene << " " << mode << ": " << line;
      }
    }
}

/// Mean linear radiance of each of n x n regions of an image, over the pixels the mask keeps.
std::vector<double> region_means(const Image& im, const std::vector<char>& keep, int n) {
  std::vector<double> sum(size_t(n * n), 0), count(size_t(n * n), 0);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const size_t i = size_t(y) * size_t(im.width) + size_t(x);
      if (!keep[i]) continue;
      const size_t r = size_t(y * n / im.height * n + x * n / im.width);
      const Color c = im.rgb(x, y);
      sum[r] += (c.x + c.y + c.z) / 3;
      count[r] += 1;
    }
  for (size_t r = 0; r < sum.size(); ++r) sum[r] = count[r] > 0 ? sum[r] / count[r] : -1;
  return sum;
}

/// three.js's picture of a baked scene, decoded to linear values in [0, 1].
Image three_render(const fs::path& gltf, int w, int h, const fs::path& work) {
  test::TempDir profile("caustic-chromium");
  const std::string url = "file://" + (kJs / "render.html").string() + "?scene=" + "file://" +
                          gltf.string() + "&w=" + std::to_string(w) + "&h=" + std::to_string(h);
  const auto [status, dom] = shell(
      "timeout 120 chromium --headless --no-sandbox --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--allow-file-access-from-files --enable-unsafe-swiftshader --use-angle=swiftshader "
      "--virtual-time-budget=60000 --user-data-dir=" +
      quoted(profile.path()) + " --dump-dom '" + url + "' 2>/dev/null");
  EXPECT_EQ(status, 0) << dom;
  const std::string key = "data:image/png;base64,";
  const size_t at = dom.find(key);
  if (at == std::string::npos) {
    ADD_FAILURE() << "three.js rendered nothing:\n" << dom.substr(0, 4000);
    return {};
  }
  const size_t end = dom.find('<', at);
  const std::string data = dom.substr(at + key.size(), end - at - key.size());
  std::string png;
  int bits = 0, value = 0;
  for (char c : data) {
    const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* p = std::strchr(kDigits, c);
    if (!p || c == 0) continue;
    value = value << 6 | int(p - kDigits);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      png += char((value >> bits) & 255);
    }
  }
  const fs::path file = work / "three.png";
  std::ofstream(file, std::ios::binary) << png;
  Image im = read_image(file.string());
  for (float& v : im.pixels) v = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
  return im;
}

struct Comparison {
  double mean_ratio = 0;       // three.js mean / caustic mean
  double worst_region = 0;     // largest |ratio - mean_ratio| over the regions
  std::vector<double> ratios;  // per region, three.js / caustic
};

/// Compares where neither image is clipped (the light itself saturates both at 1).
Comparison compare(const Image& three, const Image& caustic, int regions) {
  std::vector<char> keep(size_t(caustic.width) * size_t(caustic.height));
  for (int y = 0; y < caustic.height; ++y)
    for (int x = 0; x < caustic.width; ++x) {
      const Color c = caustic.rgb(x, y);
      keep[size_t(y) * size_t(caustic.width) + size_t(x)] = std::max({c.x, c.y, c.z}) < 0.9f;
    }
  const auto a = region_means(three, keep, regions), b = region_means(caustic, keep, regions);
  Comparison out;
  double sa = 0, sb = 0;
  for (size_t r = 0; r < a.size(); ++r)
    if (b[r] > 0.01) sa += a[r], sb += b[r];
  out.mean_ratio = sa / sb;
  for (size_t r = 0; r < a.size(); ++r) {
    if (!(b[r] > 0.01)) continue;
    out.ratios.push_back(a[r] / b[r]);
    out.worst_region = std::max(out.worst_region, std::fabs(a[r] / b[r] / out.mean_ratio - 1));
  }
  return out;
}

std::string ratios_text(const Comparison& c) {
  std::string s;
  for (double r : c.ratios) s += std::to_string(r).substr(0, 5) + " ";
  return s;
}

TEST(BakeEngines, ThreeJsShowsTheBakedLightAsCausticRendersIt) {
  // The diffuse Cornell box (lit by its emissive ceiling panel) and the same box lit by a point
  // light, baked and rendered by caustic's lightmap method from the same photon count; three.js
  // sees the camera, the materials, the lightmaps and the lights of the baked file.
  test::TempDir dir("caustic-three");
  const int w = 96, h = 96;
  const std::vector<std::string> photons = {"--photons", "1M", "--lightmap-texels", "16k"};
  auto with = [&](std::vector<std::string> a) {
    a.insert(a.end(), photons.begin(), photons.end());
    a.push_back("-q");
    return a;
  };
  const std::string panel_lit = "scenes/cornell-diffuse/cornell-diffuse.gltf";
  for (const std::string& scene : {panel_lit, point_lit_box(dir.path()).string()}) {
    const std::string name = fs::path(scene).stem().string();
    const fs::path ref_path = dir.path() / (name + "-ref.exr");
    auto r = run_caustic(
        with({"render", scene, "-o", ref_path.string(), "--method", "lightmap", "--width",
              std::to_string(w), "--height", std::to_string(h), "--spp", "16"}),
        dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    Image ref = read_image(ref_path.string());
    for (float& v : ref.pixels) v = std::min(v, 1.0f);  // what an 8-bit display shows

    // Unlit materials ignore lights, so the point-lit box is seen in lightmap mode only.
    for (const char* mode : {"lightmap", "unlit"}) {
      if (scene != panel_lit && std::string(mode) == "unlit") continue;
      const fs::path baked = dir.path() / (name + "-" + mode + ".gltf");
      r = run_caustic(with({"bake", scene, "-o", baked.string(), "--bake-mode", mode}), dir.path());
      ASSERT_EQ(r.status, 0) << r.err;
      const Image three = three_render(baked, w, h, dir.path());
      ASSERT_EQ(three.width, w);
      ASSERT_EQ(three.height, h);
      const Comparison c = compare(three, ref, 4);
      // Tolerances, from what was measured (mean 0.979 lightmap, 1.005 unlit on the panel-lit
      // box; 0.975 lightmap on the point-lit one; worst region 8-10% at 16k and at 64k texels
      // alike). Mean: three.js's standard material takes the specular lobe's share (F0 = 0.04
      // at roughness 1) out of the diffuse light, so a lightmapped surface is about 2% darker
      // than a Lambertian one; the unlit texture is the Lambertian value itself; 8-bit
      // quantisation and the two bakes' photon noise add under 1%. Had the bake left the point
      // light in the file, three.js would add its direct light to the lightmaps' (which hold
      // it already): 1.46 was measured so. Regions: the lightmap holds direct light too,
      // blurred over its texels and filter, where the lightmap method traces shadow rays per
      // pixel: contact shadows at the boxes' feet come out brighter (up to 10% over a region),
      // the rest within 5%.
      const bool lightmap = std::string(mode) == "lightmap";
      std::printf(
          "%s: three.js %s / caustic lightmap: mean %.4f, worst region %.4f off; "
          "regions %s\n",
          name.c_str(), mode, c.mean_ratio, c.worst_region, ratios_text(c).c_str());
      EXPECT_NEAR(c.mean_ratio, lightmap ? 0.975 : 1.0, 0.03) << name << " " << mode;
      EXPECT_LT(c.worst_region, 0.15) << name << " " << mode;
    }
  }
}

}  // namespace
}  // namespace caustic
