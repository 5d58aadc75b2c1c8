#include "core/image_io.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTestFile.h>
#include <OpenEXR/ImfThreading.h>
#include <stb_image.h>
#include <stb_image_write.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "core/oiio.h"

namespace caustic {

namespace {

namespace fs = std::filesystem;

/// Temporary name beside `path` that keeps its extension.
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

/// Runs write(tmp) on a temporary file beside `path`, then renames it over `path`; on any
/// failure the temporary file is removed and the error names `path`.
template <typename Write>
void write_atomic(const std::string& path, Write write) {
  const std::string tmp = temporary_name(path);
  try {
    write(tmp);
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + e.what());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot move the finished image into place: " + ec.message());
  }
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

/// Channel order of a read image: R G B A first, then each layer ("albedo.R", ...) in name
/// order with its R G B A first, so that Image::rgb reads channels 0..2.
bool channel_before(const std::string& a, const std::string& b) {
  auto split = [](const std::string& s) {
    const size_t dot = s.rfind('.');
    return dot == std::string::npos
               ? std::pair<std::string, std::string>{"", s}
               : std::pair<std::string, std::string>{s.substr(0, dot), s.substr(dot + 1)};
  };
  auto rank = [](const std::string& c) {
    static const char* kOrder[] = {"R", "G", "B", "A"};
    for (int i = 0; i < 4; ++i)
      if (c == kOrder[i]) return i;
    return 4;
  };
  const auto [la, ca] = split(a);
  const auto [lb, cb] = split(b);
  if (la != lb) return la < lb;
  if (rank(ca) != rank(cb)) return rank(ca) < rank(cb);
  return ca < cb;
}

Image read_exr(const std::string& path) {
  Imf::InputFile file(path.c_str());
  const Imath::Box2i dw = file.header().dataWindow();
  Image img;
  img.width = dw.max.x - dw.min.x + 1;
  img.height = dw.max.y - dw.min.y + 1;
  for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) {
    img.channels.push_back(it.name());
    img.floating_point |= it.channel().type != Imf::UINT;  // HALF or FLOAT
  }
  std::stable_sort(img.channels.begin(), img.channels.end(), channel_before);
  const size_t n = img.channels.size();
  img.pixels.assign(static_cast<size_t>(img.width) * img.height * n, 0.0f);
  Imf::FrameBuffer fb;
  const size_t xs = sizeof(float) * n, ys = xs * static_cast<size_t>(img.width);
  for (size_t c = 0; c < n; ++c) {
    // The slice's base is where pixel (0, 0) would be: the data window may start elsewhere.
    char* base = reinterpret_cast<char*>(img.pixels.data() + c) -
                 static_cast<ptrdiff_t>(dw.min.x) * xs - static_cast<ptrdiff_t>(dw.min.y) * ys;
    fb.insert(img.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
  }
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
  for (auto it = file.header().begin(); it != file.header().end(); ++it)
    if (const auto* a = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
      img.metadata.emplace_back(it.name(), a->value());
  return img;
}

/// PNG, JPEG, HDR, ... through stb_image: 8- and 16-bit values scaled to [0, 1] (no transfer
/// curve undone), HDR as stored.
Image read_stb(const std::string& path) {
  int w = 0, h = 0, n = 0;
  Image img;
  auto fill = [&](auto* data, float full) {  // full: the value that reads as 1
    img.width = w;
    img.height = h;
    img.pixels.resize(static_cast<size_t>(w) * h * n);
    for (size_t i = 0; i < img.pixels.size(); ++i)
      img.pixels[i] = static_cast<float>(data[i]) / full;
    stbi_image_free(data);
  };
  if (stbi_is_hdr(path.c_str())) {
    img.floating_point = true;
    if (float* d = stbi_loadf(path.c_str(), &w, &h, &n, 0)) fill(d, 1.0f);
  } else if (stbi_is_16_bit(path.c_str())) {
    if (stbi_us* d = stbi_load_16(path.c_str(), &w, &h, &n, 0)) fill(d, 65535.0f);
  } else if (stbi_uc* d = stbi_load(path.c_str(), &w, &h, &n, 0)) {
    fill(d, 255.0f);
  }
  if (img.pixels.empty()) {
    const char* why = stbi_failure_reason();
    throw std::runtime_error(path + ": cannot read image: " + (why ? why : "unknown format"));
  }
  static const std::vector<std::string> kNames[] = {
      {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
  img.channels = kNames[n - 1];
  return img;
}

}  // namespace

void write_file_atomic(const std::string& path,
                       const std::function<void(const std::string& tmp)>& write) {
  write_atomic(path, write);
}

float linear_to_srgb(float v) {
  v = clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void write_exr(const std::string& path, const Image& image) {
  if (lower_extension(path) != ".exr")
    throw std::runtime_error(path + ": an OpenEXR image must be named .exr");
  const size_t n = image.channels.size();
  if (image.width <= 0 || image.height <= 0 || n == 0 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height * n)
    throw std::runtime_error(path +
                             ": image has no pixels or a pixel count that does not match its size");
  // OpenEXR compresses blocks of scanlines on its own thread pool: one thread per core, set
  // up by the first write.
  static std::once_flag pool;
  std::call_once(pool, [] {
    Imf::setGlobalThreadCount(static_cast<int>(std::thread::hardware_concurrency()));
  });
  write_atomic(path, [&](const std::string& tmp) {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const auto& [name, value] : image.metadata)
      header.insert(name, Imf::StringAttribute(value));
    Imf::FrameBuffer fb;
    const size_t xs = sizeof(float) * n, ys = xs * static_cast<size_t>(image.width);
    for (size_t c = 0; c < n; ++c) {
      header.channels().insert(image.channels[c], Imf::Channel(Imf::FLOAT));
      // OpenEXR's slices take a non-const base but only read it when writing.
      char* base = const_cast<char*>(reinterpret_cast<const char*>(image.pixels.data() + c));
      fb.insert(image.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
    }
    Imf::OutputFile file(tmp.c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(image.height);
  });
}

void write_png(const std::string& path, const Image& image) {
  if (lower_extension(path) != ".png")
    throw std::runtime_error(path + ": a PNG image must be named .png");
  std::vector<uint8_t> rgb(static_cast<size_t>(image.width) * image.height * 3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < 3; ++c) {
        float v = image.at(x, y, c);
        if (!std::isfinite(v)) v = 0;
        rgb[(static_cast<size_t>(y) * image.width + x) * 3 + c] =
            static_cast<uint8_t>(std::lround(linear_to_srgb(v) * 255.0f));
      }
  write_atomic(path, [&](const std::string& tmp) {
    if (!stbi_write_png(tmp.c_str(), image.width, image.height, 3, rgb.data(), image.width * 3))
      throw std::runtime_error("stb_image_write could not write the PNG");
  });
}

void write_image(const std::string& path, const Image& image) {
  const std::string ext = lower_extension(path);
  if (ext == ".exr") return write_exr(path, image);
  if (ext == ".png") return write_png(path, image);
  const OiioApi& api = oiio();
  write_atomic(path, [&](const std::string& tmp) { api.write(tmp, image); });
}

bool can_write_image(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".exr" || ext == ".png" || (!ext.empty() && oiio().can_write(path));
}

namespace {

/// A one- or two-channel (grey) image as R G B (+ A), so that Image::rgb reads it.
Image grey_as_rgb(Image img) {
  if (img.channels.empty() || img.channels.size() > 2 || img.channels[0] == "R") return img;
  const size_t n = img.channels.size(), m = n + 2;
  std::vector<float> px(img.pixels.size() / n * m);
  for (size_t i = 0; i < img.pixels.size() / n; ++i) {
    for (size_t c = 0; c < 3; ++c) px[i * m + c] = img.pixels[i * n];
    if (n == 2) px[i * m + 3] = img.pixels[i * n + 1];
  }
  img.pixels = std::move(px);
  img.channels = n == 2 ? std::vector<std::string>{"R", "G", "B", "A"}
                        : std::vector<std::string>{"R", "G", "B"};
  return img;
}

}  // namespace

Image read_image(const std::string& path) {
  if (!fs::is_regular_file(path))
    throw std::runtime_error(path + ": cannot read image: no such file");
  if (Imf::isOpenExrFile(path.c_str())) {
    try {
      return read_exr(path);
    } catch (const std::exception& e) {
      throw std::runtime_error(path + ": cannot read image: " + e.what());
    }
  }
  int w = 0, h = 0, n = 0;
  if (stbi_info(path.c_str(), &w, &h, &n)) return read_stb(path);
  return grey_as_rgb(oiio().read(path));
}

}  // namespace caustic
