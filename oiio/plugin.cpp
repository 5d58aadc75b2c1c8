// The OpenImageIO plugin (libcaustic_oiio.so, see core/oiio.h): image files of every format
// OIIO reads and writes, and MIP-mapped, footprint-filtered textures through its TextureSystem.
// Opened with dlopen by core/oiio.cpp; its one exported symbol is caustic_oiio_api.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "core/oiio.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

/// Formats whose files hold 8-bit display values: written with the sRGB curve, clamped.
bool display_format(const std::string& path) {
  static const char* kDisplay[] = {".png", ".jpg",  ".jpeg", ".jpe", ".bmp", ".tga",
                                   ".gif", ".webp", ".ppm",  ".pnm", ".pgm", ".ico"};
  const std::string ext = lower_extension(path);
  return std::any_of(std::begin(kDisplay), std::end(kDisplay),
                     [&](const char* e) { return ext == e; });
}

float srgb_encode(float v) {
  if (!std::isfinite(v)) return 0;
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void write(const std::string& path, const Image& image) {
  if (image.channels.size() < 3 ||
      image.pixels.size() != size_t(image.width) * size_t(image.height) * image.channels.size())
    throw std::runtime_error(path + ": the image has no R G B pixels to write");
  auto out = OIIO::ImageOutput::create(path);
  if (!out)
    throw std::runtime_error(path + ": OpenImageIO cannot write this format (" + OIIO::geterror() +
                             ")");
  const bool display = display_format(path);
  OIIO::ImageSpec spec(image.width, image.height, 3,
                       display ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B"};
  for (const auto& [name, value] : image.metadata) {
    spec.attribute(name, value);  // kept by formats with free-form metadata (PNG text, ...)
    if (name == "caustic:command") spec.attribute("ImageDescription", value);  // TIFF, JPEG, ...
    if (name == "caustic:version") spec.attribute("Software", value);
  }
  std::vector<float> rgb(size_t(image.width) * size_t(image.height) * 3);
  const size_t n = image.channels.size();
  for (size_t i = 0; i < rgb.size() / 3; ++i)
    for (size_t c = 0; c < 3; ++c) {
      const float v = image.pixels[i * n + c];
      rgb[i * 3 + c] = display ? srgb_encode(v) : v;
    }
  if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, rgb.data()) ||
      !out->close())
    throw std::runtime_error(path + ": " + out->geterror());
}

bool can_write(const std::string& path) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) OIIO::geterror();  // clear the message
  return out != nullptr;
}

Image read(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw std::runtime_error(path + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  for (int c = int(img.channels.size()); c < spec.nchannels; ++c)
    img.channels.push_back("channel" + std::to_string(c));
  img.pixels.resize(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw std::runtime_error(path + ": cannot read image: " + in->geterror());
  for (const OIIO::ParamValue& p : spec.extra_attribs)
    if (p.type() == OIIO::TypeDesc::STRING)
      img.metadata.emplace_back(p.name().string(), p.get_string());
  img.floating_point = spec.format.is_floating_point();
  return img;
}

// ---- textures

OIIO::TextureSystem* texture_system() {
  static OIIO::TextureSystem* ts = [] {
    OIIO::TextureSystem* t = OIIO::TextureSystem::create(true);
    t->attribute("max_memory_MB", 1024.0f);
    return t;
  }();
  return ts;
}

class Texture final : public OiioTexture {
 public:
  Texture(std::string file) : file_(std::move(file)), name_(file_) {
    handle_ = texture_system()->get_texture_handle(name_);
    if (!handle_) throw std::runtime_error(file_ + ": " + texture_system()->geterror());
    opt_.swrap = opt_.twrap = OIIO::TextureOpt::WrapPeriodic;
    // Bilinear within a level (OIIO magnifies with a B-spline by default, which blurs).
    opt_.interpmode = OIIO::TextureOpt::InterpBilinear;
  }
  ~Texture() override {
    texture_system()->invalidate(name_);
    std::error_code ec;
    fs::remove(file_, ec);
  }
  Color lookup(Vec2 uv, Vec2 dx, Vec2 dy) const override {
    float rgb[3] = {0, 0, 0};
    OIIO::TextureOpt opt = opt_;
    texture_system()->texture(handle_, texture_system()->get_perthread_info(), opt, uv.x, uv.y,
                              dx.x, dx.y, dy.x, dy.y, 3, rgb);
    return {rgb[0], rgb[1], rgb[2]};
  }

 private:
  std::string file_;
  OIIO::ustring name_;
  OIIO::TextureSystem::TextureHandle* handle_ = nullptr;
  OIIO::TextureOpt opt_;
};

std::unique_ptr<OiioTexture> make_texture(const std::string& name, int width, int height,
                                          const std::vector<Color>& texels,
                                          const std::string& scratch_dir) {
  static std::atomic<int> counter{0};
  if (width < 1 || height < 1 || texels.size() != size_t(width) * size_t(height))
    throw std::runtime_error(name + ": texture has no texels or a count that does not match");
  const std::string file = (fs::path(scratch_dir) / ("caustic-texture-" + std::to_string(getpid()) +
                                                     "-" + std::to_string(counter++) + ".exr"))
                               .string();
  std::vector<float> data(texels.size() * 3);
  for (size_t i = 0; i < texels.size(); ++i)
    for (int c = 0; c < 3; ++c) data[i * 3 + size_t(c)] = texels[i][c];
  const OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
  const OIIO::ImageBuf buf(spec, data.data());
  OIIO::ImageSpec config;
  config.tile_width = config.tile_height = 64;
  config.attribute("wrapmodes", "periodic");
  config.attribute("maketx:filtername", "box");
  config.attribute("compression", "zip");
  if (!OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, buf, file, config))
    throw std::runtime_error(name + ": cannot make a MIP-mapped texture: " + OIIO::geterror());
  return std::make_unique<Texture>(file);
}

const char* version() { return OIIO_VERSION_STRING; }

}  // namespace
}  // namespace caustic

extern "C" __attribute__((visibility("default"))) const caustic::OiioApi* caustic_oiio_api() {
  static const caustic::OiioApi api = {caustic::OiioApi::kAbi, caustic::write,
                                       caustic::can_write,     caustic::read,
                                       caustic::make_texture,  caustic::version};
  return &api;
}
