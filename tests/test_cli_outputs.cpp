// What the caustic command prints and writes: -q prints nothing, the default stderr is the
// progress bars and a short summary (each map decision once), -v everything; images in any
// format by the extension of -o; EXR headers that record what made the image (caustic inspect
// prints them), merged ones too; caustic compare's figures and difference image; a TIFF study
// reference.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::run_caustic;

class CliOutputs : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  test::CommandResult run(std::vector<std::string> args) { return run_caustic(args, dir_); }
  std::string out() const { return test::slurp(dir_ / "stdout"); }
  test::TempDir tmp_{"caustic-outputs"};
  const fs::path& dir_ = tmp_.path();
};

const std::vector<std::string> kSmall = {"--width",   "16", "--height",          "16", "--spp", "1",
                                         "--photons", "2k", "--caustic-photons", "1k"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

TEST_F(CliOutputs, QuietPrintsNothingDefaultIsShortVerboseIsComplete) {
  auto quiet = run(with({"render", "-o", path("q.exr"), "-q"}, kSmall));
  ASSERT_EQ(quiet.status, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  EXPECT_TRUE(fs::exists(path("q.exr")));

  auto normal = run(with({"render", "-o", path("n.exr")}, kSmall));
  ASSERT_EQ(normal.status, 0) << normal.err;
  int summary = 0;
  for (const std::string& line : normal.err_lines())
    if (line.find("] ") == std::string::npos || line.find('%') == std::string::npos) ++summary;
  EXPECT_LE(summary, 10) << normal.err;  // progress bars aside
  for (const char* d : {"caustic map:", "global map:", "shadow map:", "irradiance cache:"})
    EXPECT_EQ(count(normal.err, d), 1u) << d << " once:\n" << normal.err;
  EXPECT_NE(normal.err.find("pm, 16 x 16 px, 1 spp"), std::string::npos) << normal.err;
  EXPECT_NE(normal.err.find("rays/s"), std::string::npos) << normal.err;
  EXPECT_NE(normal.err.find("wrote " + path("n.exr")), std::string::npos) << normal.err;
  EXPECT_EQ(normal.err.find("stats:"), std::string::npos) << normal.err;

  auto verbose = run(with({"render", "-o", path("v.exr"), "-v"}, kSmall));
  ASSERT_EQ(verbose.status, 0) << verbose.err;
  EXPECT_NE(verbose.err.find("stats:"), std::string::npos);
  EXPECT_NE(verbose.err.find("rays per second"), std::string::npos);
  EXPECT_GT(verbose.err_lines().size(), normal.err_lines().size() + 20);

  auto both = run(with({"render", "-o", path("b.exr"), "-q", "-v"}, kSmall));
  EXPECT_EQ(both.status, 2);
  EXPECT_EQ(both.err_lines().size(), 1u) << both.err;
  EXPECT_FALSE(fs::exists(path("b.exr")));

  for (std::vector<std::string> quiet_run :
       {std::vector<std::string>{"bake", "scenes/cornell-diffuse/cornell-diffuse.gltf", "-o",
                                 path("baked.gltf"), "--photons", "20k", "-q"},
        {"maps", "--out", path("maps"), "--photons", "5k", "--caustic-photons", "5k",
         "--shadow-photons", "5k", "-q", "--width", "16", "--height", "16"},
        {"study", "scenes/furnace-0.5/furnace-0.5.gltf", "--methods", "path", "--spp-budgets", "1",
         "--repeats", "2", "--analytic", "2", "--width", "8", "--out", path("study"), "-q"}}) {
    auto r = run(quiet_run);
    EXPECT_EQ(r.status, 0) << quiet_run[0] << ": " << r.err;
    EXPECT_EQ(r.err, "") << quiet_run[0];
  }
}

TEST_F(CliOutputs, ExrHeaderRecordsWhatMadeItAndInspectPrintsIt) {
  auto r = run(with({"render", "-o", path("m.exr"), "--seed", "7", "--method", "path", "-q"},
                    {"--width", "12", "--height", "10", "--spp", "3"}));
  ASSERT_EQ(r.status, 0) << r.err;
  const Image img = read_image(path("m.exr"));
  std::map<std::string, std::string> meta(img.metadata.begin(), img.metadata.end());
  EXPECT_EQ(meta["caustic:method"], "path");
  EXPECT_EQ(meta["caustic:seed"], "7");
  EXPECT_EQ(meta["caustic:spp"], "3");
  EXPECT_NE(meta["caustic:command"].find("render -o " + path("m.exr") + " --seed 7"),
            std::string::npos)
      << meta["caustic:command"];
  EXPECT_TRUE(fs::path(meta["caustic:scene"]).is_absolute());
  EXPECT_NE(meta["caustic:scene"].find("scenes/cornell-box/cornell-box.gltf"), std::string::npos);
  EXPECT_GT(std::stod(meta["caustic:render_seconds"]), 0);
  EXPECT_NE(meta["caustic:passes"].find("render"), std::string::npos) << meta["caustic:passes"];
  ASSERT_EQ(run({"--version"}).status, 0);
  const std::string version = out();
  EXPECT_EQ(version.rfind("caustic ", 0), 0u) << version;
  EXPECT_NE(version.find("(git "), std::string::npos) << version;
  EXPECT_EQ(meta["caustic:version"] + "\n", version);

  ASSERT_EQ(run({"inspect", path("m.exr")}).status, 0);
  const std::string shown = out();
  for (const char* line : {"size: 12 x 10 px", "method: path", "seed: 7", "spp: 3", "scene: ",
                           "render_seconds: ", "passes: ", "version: caustic ", "command: "})
    EXPECT_NE(shown.find(line), std::string::npos) << line << " in\n" << shown;
  auto flags = run({"inspect", path("m.exr"), "--method", "pm"});
  EXPECT_EQ(flags.status, 2);
  EXPECT_EQ(flags.err_lines().size(), 1u) << flags.err;

  // Progressive photon mapping: its photon passes, in the header and in the summary line.
  auto p = run(with({"render", "-o", path("s.exr"), "--method", "sppm", "--passes", "3"},
                    {"--width", "12", "--height", "10", "--spp", "1", "--photons", "2k",
                     "--caustic-photons", "1k"}));
  ASSERT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.err.find("sppm, 12 x 10 px, 3 spp in 3 photon passes"), std::string::npos) << p.err;
  const Image sppm = read_image(path("s.exr"));
  std::map<std::string, std::string> sm(sppm.metadata.begin(), sppm.metadata.end());
  EXPECT_EQ(sm["caustic:photon_passes"], "3");
}

TEST_F(CliOutputs, MergedImageRecordsWhatMadeItInAnyFormat) {
  const std::vector<std::string> base = {"render", "--method", "path", "--seed",   "5", "--spp",
                                         "4",      "--width",  "12",   "--height", "8", "-q"};
  ASSERT_EQ(run(with(base, {"--sample-range", "0:2", "-o", path("p0.exr")})).status, 0);
  ASSERT_EQ(run(with(base, {"--sample-range", "2:4", "-o", path("p1.exr")})).status, 0);
  auto r = run({"merge", path("p0.exr"), path("p1.exr"), "-o", path("m.exr"), "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const Image merged = read_image(path("m.exr"));
  std::map<std::string, std::string> meta(merged.metadata.begin(), merged.metadata.end());
  EXPECT_EQ(meta["caustic:method"], "path");
  EXPECT_EQ(meta["caustic:seed"], "5");
  EXPECT_EQ(meta["caustic:spp"], "4");
  EXPECT_EQ(meta["caustic:parts"], "2");
  EXPECT_EQ(meta["caustic:version"].rfind("caustic ", 0), 0u) << meta["caustic:version"];
  EXPECT_EQ(meta["caustic:command"].rfind("caustic merge ", 0), 0u) << meta["caustic:command"];
  ASSERT_EQ(run({"inspect", path("m.exr")}).status, 0);
  EXPECT_NE(out().find("method: path"), std::string::npos) << out();
  ASSERT_EQ(run({"merge", path("p0.exr"), path("p1.exr"), "-o", path("m.tif"), "-q"}).status, 0);
  const Image tif = read_image(path("m.tif"));
  ASSERT_EQ(tif.width, 12);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 12; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(tif.rgb(x, y)[c], merged.rgb(x, y)[c]) << x << " " << y;
}

TEST_F(CliOutputs, OutputFormatFollowsTheExtension) {
  const std::vector<std::string> same = {"--seed", "3", "-q", "--method", "path"};
  ASSERT_EQ(run(with(with({"render", "-o", path("a.exr")}, kSmall), same)).status, 0);
  const Image exr = read_image(path("a.exr"));
  for (const char* name : {"a.tif", "a.hdr", "a.jpg", "a.png"}) {
    auto r = run(with(with({"render", "-o", path(name)}, kSmall), same));
    ASSERT_EQ(r.status, 0) << name << ": " << r.err;
    const Image img = read_image(path(name));
    ASSERT_EQ(img.width, 16) << name;
    ASSERT_EQ(img.height, 16) << name;
    ASSERT_GE(img.channels.size(), 3u) << name;
    const std::string n = name;
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x)
        for (int c = 0; c < 3; ++c) {
          const float want = exr.rgb(x, y)[c], got = img.rgb(x, y)[c];
          if (n == "a.tif") {  // float linear: the same numbers
            ASSERT_EQ(got, want) << x << " " << y;
          } else if (n == "a.hdr") {  // RGBE: 8-bit mantissas with a shared exponent
            ASSERT_NEAR(
                got, want,
                0.01f * std::max({exr.rgb(x, y).x, exr.rgb(x, y).y, exr.rgb(x, y).z, 1e-6f}))
                << x << " " << y;
          } else if (n == "a.png") {  // 8-bit sRGB, clamped
            ASSERT_NEAR(got, linear_to_srgb(want), 0.5f / 255 + 1e-6f) << x << " " << y;
          }
        }
  }
  const auto [status, info] = [&] {
    const std::string cmd = "oiiotool --info '" + path("a.tif") + "' > '" + path("info") + "'";
    return std::pair{std::system(cmd.c_str()), test::slurp(path("info"))};
  }();
  EXPECT_EQ(status, 0);
  EXPECT_NE(info.find("16 x   16, 3 channel, float tiff"), std::string::npos) << info;
  for (std::vector<std::string> bad : {std::vector<std::string>{"render", "-o", path("x.xyz")},
                                       {"render", "-o", path("x"), "--spp", "1"},
                                       {"render", "-o", path("x.tif"), "--aov", "albedo"}}) {
    auto r = run(bad);
    EXPECT_EQ(r.status, 2) << bad[2];
    EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
    EXPECT_FALSE(fs::exists(bad[2]));
  }
}

TEST_F(CliOutputs, CompareReportsTheDifferenceAndDrawsIt) {
  const std::vector<std::string> path_method = {"--method", "path", "-q"};
  ASSERT_EQ(
      run(with(with({"render", "-o", path("a.exr"), "--seed", "1"}, kSmall), path_method)).status,
      0);
  ASSERT_EQ(
      run(with(with({"render", "-o", path("b.exr"), "--seed", "2"}, kSmall), path_method)).status,
      0);
  auto same = run({"compare", path("a.exr"), path("a.exr"), "--stats", path("same.json")});
  ASSERT_EQ(same.status, 0) << same.err;
  EXPECT_EQ(nlohmann::json::parse(test::slurp(path("same.json")))["mse"]["value"], 0.0);
  auto r = run({"compare", path("a.exr"), path("b.exr"), "--out", path("diff.png"), "--stats",
                path("cmp.json")});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string text = out();
  for (const char* what :
       {"mean of A:", "mean of B:", "MSE:", "relative MSE:", "largest differences"})
    EXPECT_NE(text.find(what), std::string::npos) << what << " in\n" << text;
  // The figures are those of the two images.
  const Image a = read_image(path("a.exr")), b = read_image(path("b.exr"));
  double mse = 0, rel = 0, largest = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double d = a.rgb(x, y)[c] - b.rgb(x, y)[c], r2 = double(b.rgb(x, y)[c]);
        mse += d * d / (3 * 256);
        rel += d * d / (r2 * r2 + 0.01) / (3 * 256);
      }
      largest =
          std::max(largest, double(std::fabs(luminance(a.rgb(x, y)) - luminance(b.rgb(x, y)))));
    }
  const auto j = nlohmann::json::parse(test::slurp(path("cmp.json")));
  EXPECT_GT(mse, 0);
  EXPECT_NEAR(j["mse"]["value"].get<double>(), mse, 1e-6 * mse);
  EXPECT_NEAR(j["relative_mse"]["value"].get<double>(), rel, 1e-6 * rel);
  EXPECT_NEAR(j["largest_difference"]["value"].get<double>(), largest, 1e-5 * largest);
  const Image diff = read_image(path("diff.png"));
  EXPECT_EQ(diff.width, 16);
  EXPECT_EQ(diff.height, 16);
  // Different sizes and missing files: one line, exit 2, no difference image.
  ASSERT_EQ(
      run({"render", "-o", path("c.exr"), "--width", "8", "--spp", "1", "--method", "path", "-q"})
          .status,
      0);
  for (std::vector<std::string> bad :
       {std::vector<std::string>{"compare", path("a.exr"), path("c.exr"), "--out", path("bad.png")},
        {"compare", path("a.exr"), path("none.exr"), "--out", path("bad.png")}}) {
    auto e = run(bad);
    EXPECT_EQ(e.status, 2);
    EXPECT_EQ(e.err_lines().size(), 1u) << e.err;
    EXPECT_FALSE(fs::exists(path("bad.png")));
  }
}

TEST_F(CliOutputs, StudyTakesATiffReference) {
  const std::vector<std::string> size = {"--width", "8", "--height", "8"};
  ASSERT_EQ(
      run(with({"render", "-o", path("ref.tif"), "--method", "path", "--spp", "64", "-q"}, size))
          .status,
      0);
  auto r = run(with({"study", "--methods", "path", "--spp-budgets", "1", "--repeats", "2",
                     "--reference", path("ref.tif"), "--out", path("study"), "-q"},
                    size));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("study/study.json")));
}

}  // namespace
}  // namespace caustic
