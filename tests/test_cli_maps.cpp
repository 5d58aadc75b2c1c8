// `caustic maps` as a user runs it: every picture, point cloud and maps.json is written, the
// counts in maps.json agree with the PLY files, a scene without ideal specular surfaces gets
// an empty caustic map (and says why), and bad flags fail cleanly.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::run_caustic;

class CliMaps : public ::testing::Test {
 protected:
  test::CommandResult maps(const std::string& scene, const std::string& out,
                           std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {"maps",
                                  scene,
                                  "--out",
                                  (dir_ / out).string(),
                                  "--width",
                                  "32",
                                  "--height",
                                  "32",
                                  "--photons",
                                  "5000",
                                  "--caustic-photons",
                                  "2000",
                                  "--shadow-photons",
                                  "3000",
                                  "--spp",
                                  "1",
                                  "-q"};
    a.insert(a.end(), extra.begin(), extra.end());
    return run_caustic(a, dir_);
  }
  /// Vertex count from a PLY header.
  static long ply_vertices(const fs::path& p) {
    std::string s = test::slurp(p);
    auto at = s.find("element vertex ");
    return at == std::string::npos ? -1 : std::stol(s.substr(at + 15));
  }
  test::TempDir tmp_{"caustic-maps"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(CliMaps, WritesEveryPictureCloudAndJson) {
  auto r = maps("scenes/cornell-box/cornell-box.gltf", "m");
  ASSERT_EQ(r.status, 0) << r.err;
  const fs::path m = dir_ / "m";
  for (const char* name : {"global", "caustic", "caustic-1-specular", "caustic-2-specular",
                           "caustic-3-specular", "caustic-4plus-specular", "photons-global",
                           "photons-caustic", "photons-shadow", "shadow"}) {
    ASSERT_TRUE(fs::exists(m / (std::string(name) + ".exr"))) << name;
    ASSERT_TRUE(fs::exists(m / (std::string(name) + ".png"))) << name;
    Image img = read_image((m / (std::string(name) + ".exr")).string());
    EXPECT_EQ(img.width, 32);
  }
  auto j = nlohmann::json::parse(test::slurp(m / "maps.json"));
  EXPECT_EQ(j["traversal"], "robust");  // the default
  for (const char* map : {"global", "caustic", "shadow"}) {
    const auto& e = j["maps"][map];
    EXPECT_GT(e["stored"].get<long>(), 0) << map;
    EXPECT_GE(e["emitted"].get<long>(), 1) << map;
    EXPECT_EQ(e["bytes"]["photons"].get<long>(), 32 * e["stored"].get<long>());
    EXPECT_GE(e["kdtree_build_seconds"].get<double>(), 0);
    EXPECT_GT(e["shooting_seconds"].get<double>(), 0);
    EXPECT_EQ(ply_vertices(m / (std::string(map) + ".ply")), e["stored"].get<long>()) << map;
  }
  EXPECT_GE(j["maps"]["global"]["stored"].get<long>(), 5000);
  // The caustic map's picture is bright under the glass sphere: some pixel is lit.
  Image caustic = read_image((m / "caustic-2-specular.exr").string());
  float peak = 0;
  for (float v : caustic.pixels) peak = std::max(peak, v);
  EXPECT_GT(peak, 0);
}

TEST_F(CliMaps, DiffuseSceneHasAnEmptyCausticMapAndSaysWhy) {
  auto r = maps("scenes/cornell-diffuse/cornell-diffuse.gltf", "d",
                {"--max-emitted", "20000", "--traversal", "fast"});
  ASSERT_EQ(r.status, 0) << r.err;
  auto j = nlohmann::json::parse(test::slurp(dir_ / "d" / "maps.json"));
  EXPECT_EQ(j["traversal"], "fast");
  EXPECT_EQ(j["maps"]["caustic"]["stored"].get<long>(), 0);
  EXPECT_FALSE(j["maps"]["caustic"]["note"].get<std::string>().empty());
  EXPECT_EQ(r.err, "") << "-q prints nothing: the note is in maps.json";
}

TEST_F(CliMaps, BadFlagsFailWithOneLine) {
  auto no_out = run_caustic({"maps", "--photons", "10"}, dir_);
  EXPECT_EQ(no_out.status, 2);
  EXPECT_NE(no_out.err.find("--out"), std::string::npos);
  auto bad_filter = maps("scenes/cornell-box/cornell-box.gltf", "b", {"--filter", "sinc"});
  EXPECT_EQ(bad_filter.status, 2);
  EXPECT_NE(bad_filter.err.find("--filter"), std::string::npos) << bad_filter.err;
  EXPECT_FALSE(fs::exists(dir_ / "b"));
}

}  // namespace
}  // namespace caustic
