// Image files: EXR round trips bit for bit with its layers in order, the PNG preview is the
// sRGB quantisation of the image, a data window away from the origin reads right, and bad
// input fails with the path named and no file left behind.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/image_io.h"
#include "core/rng.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("caustic-image-io-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  bool only(const std::string& name) const {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir_)) n += e.path().filename() == name ? 1 : 100;
    return n == 1;
  }
  fs::path dir_;
};

Image random_image(int w, int h, std::vector<std::string> channels, uint64_t seed) {
  Image img;
  img.width = w;
  img.height = h;
  img.channels = std::move(channels);
  Pcg32 rng(seed);
  img.pixels.resize(static_cast<size_t>(w) * h * img.channels.size());
  for (float& v : img.pixels) v = (rng.next_float() - 0.25f) * 1e3f;
  img.pixels[1] = 1e-40f;  // a denormal and an infinity survive too
  img.pixels[2] = std::numeric_limits<float>::infinity();
  return img;
}

TEST_F(ImageIo, ExrRoundTripKeepsEveryValueAndTheChannelOrder) {
  // The order the film writes (R G B, then the layers), which is not the file's own
  // (OpenEXR stores channels sorted by name: "B" before "G", "albedo.B" before "albedo.G").
  const std::vector<std::string> names = {"R",        "G",        "B",       "albedo.R",
                                          "albedo.G", "albedo.B", "depth.Z", "normal.X",
                                          "normal.Y", "normal.Z"};
  const Image img = random_image(13, 7, names, 3);
  write_exr(path("a.exr"), img);
  EXPECT_TRUE(only("a.exr")) << "a temporary file was left beside the image";
  const Image back = read_image(path("a.exr"));
  EXPECT_EQ(back.width, 13);
  EXPECT_EQ(back.height, 7);
  EXPECT_EQ(back.channels, names);
  ASSERT_EQ(back.pixels.size(), img.pixels.size());
  for (size_t i = 0; i < img.pixels.size(); ++i)
    ASSERT_EQ(std::memcmp(&back.pixels[i], &img.pixels[i], sizeof(float)), 0) << "value " << i;
}

TEST_F(ImageIo, ExrWithAnOffsetDataWindowReadsFromItsCorner) {
  // Another writer's file whose data window starts at (5, -3), in RGB channel order B G R.
  const int w = 4, h = 3;
  std::vector<float> r(w * h), g(w * h), b(w * h);
  for (int i = 0; i < w * h; ++i)
    r[i] = static_cast<float>(i), g[i] = 100.0f + i, b[i] = 200.0f + i;
  {
    Imf::Header header(Imath::Box2i({0, 0}, {20, 20}),
                       Imath::Box2i({5, -3}, {5 + w - 1, -3 + h - 1}));
    Imf::FrameBuffer fb;
    for (auto [name, v] : {std::pair{"B", &b}, {"G", &g}, {"R", &r}}) {
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      char* base = reinterpret_cast<char*>(v->data()) - (5 * sizeof(float)) + 3 * w * sizeof(float);
      fb.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float), w * sizeof(float)));
    }
    Imf::OutputFile file(path("o.exr").c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(h);
  }
  const Image img = read_image(path("o.exr"));
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  EXPECT_EQ(img.channels, (std::vector<std::string>{"R", "G", "B"}));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Color c = img.rgb(x, y);
      EXPECT_EQ(c.x, r[y * w + x]);
      EXPECT_EQ(c.y, g[y * w + x]);
      EXPECT_EQ(c.z, b[y * w + x]);
    }
}

TEST_F(ImageIo, PngIsTheSrgbQuantisationOfTheImage) {
  Image img = random_image(9, 5, {"R", "G", "B"}, 4);
  for (float& v : img.pixels) v = v * 1e-3f + 0.25f;  // mostly inside [0, 1], some clamped
  img.pixels[0] = std::nanf("");
  write_png(path("p.png"), img);
  EXPECT_TRUE(only("p.png"));
  const Image back = read_image(path("p.png"));
  ASSERT_EQ(back.channels, (std::vector<std::string>{"R", "G", "B"}));
  ASSERT_EQ(back.pixels.size(), img.pixels.size());
  for (size_t i = 0; i < img.pixels.size(); ++i) {
    const float v = std::isfinite(img.pixels[i]) ? img.pixels[i] : 0.0f;
    EXPECT_EQ(back.pixels[i], std::lround(linear_to_srgb(v) * 255.0f) / 255.0f) << i;
  }
}

TEST_F(ImageIo, BadFilesFailNamingThePathAndLeaveNothing) {
  { std::ofstream(path("not.exr")) << "this is not an image"; }
  for (const char* name : {"not.exr", "missing.exr", "missing.png"}) {
    try {
      read_image(path(name));
      ADD_FAILURE() << name << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path(name)), std::string::npos) << e.what();
    }
  }
  const Image img = random_image(2, 2, {"R", "G", "B"}, 5);
  EXPECT_THROW(write_exr(path("no-such-dir/x.exr"), img), std::runtime_error);
  EXPECT_THROW(write_png(path("no-such-dir/x.png"), img), std::runtime_error);
  EXPECT_THROW(write_exr(path("x.png"), img), std::runtime_error);
  Image short_one = img;
  short_one.pixels.pop_back();
  EXPECT_THROW(write_exr(path("short.exr"), short_one), std::runtime_error);
  EXPECT_TRUE(only("not.exr")) << "a failed write left a file";
}

}  // namespace
}  // namespace caustic
