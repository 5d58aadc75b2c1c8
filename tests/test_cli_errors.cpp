// The caustic command as a new user meets it: bad scene files and bad flags give exit status
// 2, exactly one "caustic: error: " line on stderr naming the file and the element, and no
// output file; legal-but-odd scenes give a warning and an image.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"

namespace {

namespace fs = std::filesystem;
using caustic::test::CommandResult;
using caustic::test::run_caustic;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(CAUSTIC_BINARY)) << "build the caustic target first";
    out_dir_ = make_temp("caustic-cli-out-XXXXXX");
    capture_dir_ = make_temp("caustic-cli-capture-XXXXXX");
  }
  void TearDown() override {
    fs::remove_all(out_dir_);
    fs::remove_all(capture_dir_);
  }
  static fs::path make_temp(const char* pattern) {
    std::string tmpl = (fs::temp_directory_path() / pattern).string();
    EXPECT_NE(mkdtemp(tmpl.data()), nullptr);
    return tmpl;
  }
  std::string output() const { return (out_dir_ / "out.exr").string(); }

  /// The standard small render of `scene` with extra flags appended.
  CommandResult render(const std::string& scene, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"render", scene,      "-o", output(), "--width",
                                     "16",     "--height", "16", "--spp",  "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_caustic(args, capture_dir_);
  }

  /// Exit 2, exactly one stderr line, "caustic: error: " + every part, nothing written.
  void expect_usage_error(const CommandResult& run, std::initializer_list<std::string> parts) {
    EXPECT_EQ(run.status, 2) << run.err;
    std::vector<std::string> lines = run.err_lines();
    ASSERT_EQ(lines.size(), 1u) << "stderr:\n" << run.err;
    EXPECT_EQ(lines[0].rfind("caustic: error: ", 0), 0u) << lines[0];
    for (const std::string& part : parts)
      EXPECT_NE(lines[0].find(part), std::string::npos) << "missing '" << part << "' in\n"
                                                        << lines[0];
    EXPECT_TRUE(fs::is_empty(out_dir_)) << "the failed run left files in the output folder";
  }

  /// Exit 0, a "caustic: warning: " line containing every part, and the image written.
  void expect_warning_and_image(const CommandResult& run,
                                std::initializer_list<std::string> parts) {
    EXPECT_EQ(run.status, 0) << run.err;
    bool found = false;
    for (const std::string& line : run.err_lines()) {
      if (line.rfind("caustic: warning: ", 0) != 0) continue;
      bool all = true;
      for (const std::string& part : parts) all = all && line.find(part) != std::string::npos;
      found = found || all;
    }
    EXPECT_TRUE(found) << "no matching warning in stderr:\n" << run.err;
    EXPECT_TRUE(fs::exists(output())) << "no image written";
    EXPECT_EQ(run.err.find("caustic: error: "), std::string::npos) << run.err;
  }

  fs::path out_dir_, capture_dir_;
};

std::string bad(const std::string& name) { return "tests/data/bad/" + name; }

TEST_F(CliTest, NotGltf) {
  expect_usage_error(render(bad("not-gltf.gltf")), {"not-gltf.gltf", "not a glTF 2.0 file"});
}

TEST_F(CliTest, MissingBin) {
  expect_usage_error(render(bad("missing-bin.gltf")),
                     {"missing-bin.gltf", "buffer 0", "missing-bin.bin"});
}

TEST_F(CliTest, AccessorOutOfRange) {
  expect_usage_error(render(bad("accessor-out-of-range.gltf")),
                     {"accessor-out-of-range.gltf", "mesh 0 primitive 0", "POSITION accessor 0"});
}

TEST_F(CliTest, IndexOutOfRange) {
  expect_usage_error(render(bad("index-out-of-range.gltf")),
                     {"index-out-of-range.gltf", "mesh 0 primitive 0", "index 7"});
}

TEST_F(CliTest, NanPosition) {
  expect_usage_error(render(bad("nan-position.gltf")),
                     {"nan-position.gltf", "mesh 0 primitive 0", "POSITION", "vertex 1"});
}

TEST_F(CliTest, InfPosition) {
  expect_usage_error(render(bad("inf-position.gltf")),
                     {"inf-position.gltf", "mesh 0 primitive 0", "POSITION", "vertex 2"});
}

TEST_F(CliTest, NoCamera) {
  expect_usage_error(render(bad("no-camera.gltf")), {"no-camera.gltf", "no camera"});
}

TEST_F(CliTest, RequiredExtension) {
  expect_usage_error(render(bad("required-extension.gltf")),
                     {"required-extension.gltf", "extensionsRequired", "EXT_unknown_thing"});
}

TEST_F(CliTest, MissingSceneFile) {
  expect_usage_error(render(bad("no-such-scene.gltf")), {"no-such-scene.gltf"});
}

TEST_F(CliTest, ZeroAreaTriangleWarnsAndRenders) {
  expect_warning_and_image(render(bad("zero-area.gltf")),
                           {"zero-area.gltf", "mesh 0 primitive 0", "zero-area"});
}

TEST_F(CliTest, ZeroPowerLightWarnsAndRenders) {
  expect_warning_and_image(render(bad("zero-power-light.gltf")),
                           {"zero-power-light.gltf", "light 0", "zero power"});
}

const char* kGoodScene = "scenes/cornell-box/cornell-box.gltf";

TEST_F(CliTest, UnknownFlag) { expect_usage_error(render(kGoodScene, {"--bogus"}), {"--bogus"}); }

TEST_F(CliTest, UnknownTraversal) {
  expect_usage_error(render(kGoodScene, {"--traversal", "watertight"}),
                     {"--traversal", "watertight", "robust or fast"});
  // Every subcommand that builds a scene takes the flag and checks it the same way.
  const std::string out = (out_dir_ / "o").string();
  for (std::vector<std::string> args : {std::vector<std::string>{"maps", kGoodScene, "--out", out},
                                        {"bake", kGoodScene, "-o", (out_dir_ / "b.gltf").string()},
                                        {"inspect", kGoodScene},
                                        {"study", kGoodScene, "--out", out}}) {
    args.insert(args.end(), {"--traversal", "watertight"});
    expect_usage_error(run_caustic(args, capture_dir_),
                       {"--traversal", "watertight", "robust or fast"});
  }
}

TEST_F(CliTest, ZeroSamplesPerPixel) {
  std::vector<std::string> args = {"render", kGoodScene, "-o", output(), "--width",
                                   "16",     "--height", "16", "--spp",  "0"};
  expect_usage_error(run_caustic(args, capture_dir_), {"--spp"});
}

// Progressive photon mapping's flags: --passes 1..1000000, --alpha in (0, 1], both for the
// methods that render in passes only (--alpha for vcm's merging radius too).
TEST_F(CliTest, ProgressiveFlags) {
  for (const char* m : {"pm", "sppm"}) {
    expect_usage_error(render(kGoodScene, {"--method", m, "--passes", "0"}), {"--passes"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--passes", "-2"}), {"--passes"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--alpha", "0"}), {"--alpha", "(0, 1]"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--alpha", "1.5"}), {"--alpha"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--alpha", "-0.1"}), {"--alpha"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--alpha", "nan"}), {"--alpha"});
    expect_usage_error(render(kGoodScene, {"--method", m, "--alpha", "x"}), {"--alpha"});
  }
  expect_usage_error(render(kGoodScene, {"--method", "path", "--passes", "4"}),
                     {"--passes", "pm, pm-direct and sppm"});
  expect_usage_error(render(kGoodScene, {"--method", "lightmap", "--alpha", "0.5"}),
                     {"--alpha", "pm, pm-direct, sppm and vcm"});
  expect_usage_error(render(kGoodScene, {"--method", "sppm", "--aov", "caustic"}), {"--aov"});
}

TEST_F(CliTest, NegativeWidth) {
  std::vector<std::string> args = {"render", kGoodScene, "-o", output(), "--width",
                                   "-3",     "--height", "16", "--spp",  "1"};
  expect_usage_error(run_caustic(args, capture_dir_), {"--width"});
}

}  // namespace
