// `cmake --install build --prefix P` gives a command that works from anywhere: P/bin/caustic
// renders its default scene (P/share/caustic/scenes) from another folder, writes a TIFF through
// the installed OpenImageIO plugin (P/lib/caustic), and the docs are under P/share/caustic.
#include <gtest/gtest.h>

#include <cstdlib>

#include "cli_util.h"
#include "core/image_io.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;

/// Runs `binary args...` with `dir` as working folder; returns its exit status, stderr in
/// dir/stderr.
int run_in(const fs::path& dir, const fs::path& binary, std::vector<std::string> args) {
  std::string cmd = "cd '" + dir.string() + "' && '" + binary.string() + "'";
  for (const std::string& a : args) cmd += " '" + a + "'";
  cmd += " > stdout 2> stderr";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Install, InstalledCommandRendersTheDefaultSceneFromAnywhere) {
  test::TempDir prefix("caustic-prefix"), elsewhere("caustic-elsewhere");
  const fs::path build = fs::path(CAUSTIC_BINARY).parent_path();
  const std::string cmd = "cmake --install '" + build.string() + "' --prefix '" +
                          prefix.path().string() + "' > '" +
                          (elsewhere.path() / "install.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::slurp(elsewhere.path() / "install.log");
  const fs::path bin = prefix.path() / "bin/caustic";
  ASSERT_TRUE(fs::exists(bin));
  EXPECT_TRUE(fs::exists(prefix.path() / "lib/caustic/libcaustic_oiio.so"));
  EXPECT_TRUE(fs::exists(prefix.path() / "share/caustic/scenes/cornell-box/cornell-box.gltf"));
  EXPECT_TRUE(fs::exists(prefix.path() / "share/caustic/scenes/cornell-box/cornell-box.bin"));
  EXPECT_TRUE(fs::exists(prefix.path() / "share/caustic/docs/lightmaps.md"));
  EXPECT_TRUE(fs::exists(prefix.path() / "share/caustic/README.md"));

  // From a folder that is neither the source nor the build tree: the default scene is the
  // installed one, named in the image's metadata.
  ASSERT_EQ(
      run_in(elsewhere.path(), bin,
             {"render", "--width", "16", "--height", "16", "--spp", "1", "-q", "-o", "out.exr"}),
      0)
      << test::slurp(elsewhere.path() / "stderr");
  const Image img = read_image((elsewhere.path() / "out.exr").string());
  EXPECT_EQ(img.width, 16);
  std::string scene;
  for (const auto& [k, v] : img.metadata)
    if (k == "caustic:scene") scene = v;
  EXPECT_EQ(fs::path(scene),
            fs::canonical(prefix.path()) / "share/caustic/scenes/cornell-box/cornell-box.gltf")
      << scene;
  ASSERT_EQ(
      run_in(elsewhere.path(), bin,
             {"render", "--width", "8", "--height", "8", "--spp", "1", "-q", "-o", "out.tif"}),
      0)
      << test::slurp(elsewhere.path() / "stderr");
  EXPECT_EQ(read_image((elsewhere.path() / "out.tif").string()).width, 8);
}

}  // namespace
}  // namespace caustic
