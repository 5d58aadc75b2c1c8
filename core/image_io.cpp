#include "core/image_io.h"

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace caustic {

namespace {

namespace fs = std::filesystem;

/// Temporary name beside `path` that keeps its extension (OpenImageIO picks the format by it).
std::string temporary_name(const std::string& path) {
  static std::atomic<int> counter{0};
  fs::path p(path);
  // (Built by appending: g++ 12 warns falsely (-Wrestrict) on "literal" + std::string&&.)
  std::string name = ".";
  name += p.stem().string();
  name += ".partial-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  name += p.extension().string();
  return (p.parent_path() / name).string();
}

void write_atomic(const std::string& path, const OIIO::ImageSpec& spec, OIIO::TypeDesc type, const void* data) {
  std::string tmp = temporary_name(path);
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw std::runtime_error(path + ": cannot write this image format (" + OIIO::geterror() + ")");
  if (!out->open(tmp, spec)) {
    std::string err = out->geterror();
    throw std::runtime_error(path + ": cannot open for writing: " + err);
  }
  bool ok = out->write_image(type, data);
  std::string err = out->geterror();
  ok = out->close() && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + err);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot move the finished image into place: " + ec.message());
  }
}

}  // namespace

float linear_to_srgb(float v) {
  v = clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void write_exr(const std::string& path, const Image& image) {
  OIIO::ImageSpec spec(image.width, image.height, static_cast<int>(image.channels.size()), OIIO::TypeDesc::FLOAT);
  spec.channelnames = image.channels;
  spec.attribute("compression", "zip");
  write_atomic(path, spec, OIIO::TypeDesc::FLOAT, image.pixels.data());
}

void write_png(const std::string& path, const Image& image) {
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 3);
  std::vector<uint8_t> rgb(static_cast<size_t>(image.width) * image.height * 3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < 3; ++c) {
        float v = image.at(x, y, c);
        if (!std::isfinite(v)) v = 0;
        rgb[(static_cast<size_t>(y) * image.width + x) * 3 + c] =
            static_cast<uint8_t>(std::lround(linear_to_srgb(v) * 255.0f));
      }
  write_atomic(path, spec, OIIO::TypeDesc::UINT8, rgb.data());
}

Image read_image(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw std::runtime_error(path + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  img.pixels.resize(static_cast<size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw std::runtime_error(path + ": cannot read image: " + in->geterror());
  in->close();
  return img;
}

}  // namespace caustic
