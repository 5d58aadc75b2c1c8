#include "core/partial.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTestFile.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "core/image_io.h"

namespace caustic {

namespace {

/// The double accumulators of Film::Pixel, by channel-name stem: sum, sum2, splat x R G B.
constexpr const char* kStems[] = {"sum", "sum2", "splat"};
constexpr const char* kRgb[] = {"R", "G", "B"};
double* accumulator(Film::Pixel& p, int stem) {
  return stem == 0 ? p.sum : (stem == 1 ? p.sum2 : p.splat);
}

std::string attr(const Imf::Header& h, const char* name, const std::string& path) {
  const auto* a = h.findTypedAttribute<Imf::StringAttribute>(name);
  if (!a) throw std::runtime_error(path + ": partial render lacks the attribute " + name);
  return a->value();
}

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

uint64_t to_u64(const std::string& s, const std::string& path, const char* what) {
  try {
    size_t used = 0;
    const unsigned long long v = std::stoull(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw std::runtime_error(path + ": partial render has a bad " + what + " '" + s + "'");
  }
}

/// The name of accumulator stem s, component c, upper or lower 32 bits.
std::string bits_channel(int s, int c, int half) {
  return std::string(kStems[s]) + "." + kRgb[c] + (half ? ".lo" : ".hi");
}

void check_crop(const std::string& path, const Film& film, const PartialInfo& info) {
  if (info.x0 < 0 || info.y0 < 0 || info.x1 > film.width() || info.y1 > film.height() ||
      info.x1 <= info.x0 || info.y1 <= info.y0 || info.width != film.width() ||
      info.height != film.height())
    throw std::runtime_error(path + ": partial render's crop does not fit its film");
}

/// A crop's pixels as a partial render's channels: nf floats (R G B, and variance R G B when
/// asked for), the sample count and, per accumulator, its 64 bits as two UINTs (18 a pixel).
struct PartialChannels {
  int nf = 0;
  std::vector<float> floats;
  std::vector<uint32_t> counts, bits;
};

/// The exact bits of pixel p's accumulators as 18 UINTs from `bits` on (high word first).
void pack_accumulators(Film::Pixel& p, uint32_t* bits) {
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 3; ++c) {
      uint64_t b;
      std::memcpy(&b, &accumulator(p, s)[c], sizeof b);
      bits[(s * 3 + c) * 2] = static_cast<uint32_t>(b >> 32);
      bits[(s * 3 + c) * 2 + 1] = static_cast<uint32_t>(b);
    }
}

PartialChannels partial_channels(const std::string& path, const Film& film,
                                 const PartialInfo& info) {
  const int w = info.x1 - info.x0, h = info.y1 - info.y0;
  const size_t n = static_cast<size_t>(w) * h;
  PartialChannels ch;
  ch.nf = 3 + (info.variance ? 3 : 0);
  const int nf = ch.nf;
  ch.floats.resize(n * nf);
  ch.counts.resize(n);
  ch.bits.resize(n * 18);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      const int fx = info.x0 + x, fy = info.y0 + y;
      const Color v = film.value(fx, fy);
      for (int c = 0; c < 3; ++c) ch.floats[i * nf + c] = v[c];
      if (info.variance) {
        const Color var = film.variance_of_mean(fx, fy);
        for (int c = 0; c < 3; ++c) ch.floats[i * nf + 3 + c] = var[c];
      }
      Film::Pixel p = film.pixel(fx, fy);
      if (p.count > UINT32_MAX)
        throw std::runtime_error(path + ": more than 2^32 samples in one pixel");
      ch.counts[i] = static_cast<uint32_t>(p.count);
      pack_accumulators(p, ch.bits.data() + i * 18);
    }
  return ch;
}

/// The header of a partial render: its frame, its crop as data window, and its attributes.
Imf::Header partial_header(const PartialInfo& info) {
  const Imath::Box2i display(Imath::V2i(0, 0), Imath::V2i(info.width - 1, info.height - 1));
  const Imath::Box2i data(Imath::V2i(info.x0, info.y0), Imath::V2i(info.x1 - 1, info.y1 - 1));
  Imf::Header header(display, data);
  header.compression() = Imf::ZIP_COMPRESSION;
  auto text = [&](const char* name, const std::string& v) {
    header.insert(name, Imf::StringAttribute(v));
  };
  text("caustic.partial", std::to_string(kPartialFormatVersion));
  text("caustic.scene", info.scene);
  text("caustic.method", info.method);
  text("caustic.seed", std::to_string(info.seed));
  text("caustic.flags", info.flags);
  text("caustic.sample_begin", std::to_string(info.sample_begin));
  text("caustic.sample_end", std::to_string(info.sample_end));
  text("caustic.samples_total", std::to_string(info.samples_total));
  if (info.passes_total > 0) {
    text("caustic.pass_begin", std::to_string(info.pass_begin));
    text("caustic.pass_end", std::to_string(info.pass_end));
    text("caustic.passes_total", std::to_string(info.passes_total));
  }
  text("caustic.splat_paths", number(info.splat_paths));
  text("caustic.variance", info.variance ? "1" : "0");
  return header;
}

/// Writes the channels to `tmp` as an OpenEXR file.
void write_partial_file(const std::string& tmp, const PartialInfo& info, PartialChannels& ch) {
  const int w = info.x1 - info.x0, h = info.y1 - info.y0;
  const int nf = ch.nf;
  Imf::Header header = partial_header(info);
  Imf::FrameBuffer fb;
  // Slices' bases are where pixel (0, 0) of the frame would be: the data window starts at
  // (x0, y0).
  auto slice = [&](const std::string& name, Imf::PixelType type, char* first, size_t xs) {
    header.channels().insert(name, Imf::Channel(type));
    const size_t ys = xs * static_cast<size_t>(w);
    char* base =
        first - static_cast<ptrdiff_t>(info.x0) * xs - static_cast<ptrdiff_t>(info.y0) * ys;
    fb.insert(name, Imf::Slice(type, base, xs, ys));
  };
  static const char* kFloatNames[] = {"R", "G", "B", "variance.R", "variance.G", "variance.B"};
  for (int c = 0; c < nf; ++c)
    slice(kFloatNames[c], Imf::FLOAT, reinterpret_cast<char*>(ch.floats.data() + c),
          sizeof(float) * nf);
  slice("count", Imf::UINT, reinterpret_cast<char*>(ch.counts.data()), sizeof(uint32_t));
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 3; ++c)
      for (int half = 0; half < 2; ++half)
        slice(bits_channel(s, c, half), Imf::UINT,
              reinterpret_cast<char*>(ch.bits.data() + (s * 3 + c) * 2 + half),
              sizeof(uint32_t) * 18);
  Imf::OutputFile file(tmp.c_str(), header);
  file.setFrameBuffer(fb);
  file.writePixels(h);
}

/// Progressive pm's pass range (caustic.pass_begin/end/passes_total), checked against the
/// sample range: pass i holds samples [i n, (i + 1) n) of n = samples_total / passes_total.
void read_pass_range(const Imf::Header& hd, const std::string& path, PartialInfo& in) {
  in.pass_begin = to_u64(attr(hd, "caustic.pass_begin", path), path, "pass range");
  in.pass_end = to_u64(attr(hd, "caustic.pass_end", path), path, "pass range");
  in.passes_total = to_u64(attr(hd, "caustic.passes_total", path), path, "pass total");
  if (!(in.pass_begin < in.pass_end && in.pass_end <= in.passes_total) ||
      in.samples_total % in.passes_total != 0 ||
      in.sample_begin != in.pass_begin * (in.samples_total / in.passes_total) ||
      in.sample_end != in.pass_end * (in.samples_total / in.passes_total))
    throw std::runtime_error(path + ": partial render's pass range " +
                             std::to_string(in.pass_begin) + ":" + std::to_string(in.pass_end) +
                             " of " + std::to_string(in.passes_total) +
                             " does not match its sample range");
}

/// A partial render's description from its header: format version, frame, crop, attributes.
PartialInfo read_partial_info(const Imf::Header& hd, const std::string& path) {
  if (!hd.findTypedAttribute<Imf::StringAttribute>("caustic.partial"))
    throw std::runtime_error(path +
                             ": not a partial render (rendered without --crop or "
                             "--sample-range: no caustic.partial attribute)");
  const std::string version = attr(hd, "caustic.partial", path);
  if (version != std::to_string(kPartialFormatVersion))
    throw std::runtime_error(path + ": partial render of format version " + version +
                             "; this caustic reads version " +
                             std::to_string(kPartialFormatVersion));
  PartialInfo in;
  const Imath::Box2i dw = hd.dataWindow(), disp = hd.displayWindow();
  if (disp.min.x != 0 || disp.min.y != 0)
    throw std::runtime_error(path + ": partial render's display window does not start at 0,0");
  in.width = disp.max.x + 1;
  in.height = disp.max.y + 1;
  in.x0 = dw.min.x;
  in.y0 = dw.min.y;
  in.x1 = dw.max.x + 1;
  in.y1 = dw.max.y + 1;
  if (in.x0 < 0 || in.y0 < 0 || in.x1 > in.width || in.y1 > in.height)
    throw std::runtime_error(path + ": partial render's data window lies outside its frame");
  in.scene = attr(hd, "caustic.scene", path);
  in.method = attr(hd, "caustic.method", path);
  in.seed = to_u64(attr(hd, "caustic.seed", path), path, "seed");
  in.flags = attr(hd, "caustic.flags", path);
  in.sample_begin = to_u64(attr(hd, "caustic.sample_begin", path), path, "sample range");
  in.sample_end = to_u64(attr(hd, "caustic.sample_end", path), path, "sample range");
  in.samples_total = to_u64(attr(hd, "caustic.samples_total", path), path, "sample total");
  if (hd.findTypedAttribute<Imf::StringAttribute>("caustic.passes_total"))
    read_pass_range(hd, path, in);
  in.splat_paths = std::stod(attr(hd, "caustic.splat_paths", path));
  in.variance = attr(hd, "caustic.variance", path) == "1";
  return in;
}

/// Pixel i of the UINT channels read: its count and its accumulators' exact bits.
Film::Pixel unpack_pixel(const std::vector<uint32_t>& counts, const std::vector<uint32_t>& bits,
                         size_t i) {
  Film::Pixel p;
  p.count = counts[i];
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 3; ++c) {
      const uint64_t b = (static_cast<uint64_t>(bits[i * 18 + (s * 3 + c) * 2]) << 32) |
                         bits[i * 18 + (s * 3 + c) * 2 + 1];
      std::memcpy(&accumulator(p, s)[c], &b, sizeof b);
    }
  return p;
}

/// The crop's pixels (row-major) from the count and accumulator channels of `file`.
std::vector<Film::Pixel> read_partial_pixels(Imf::InputFile& file, const PartialInfo& in,
                                             const std::string& path) {
  const Imf::Header& hd = file.header();
  const Imath::Box2i dw = hd.dataWindow();
  const int w = in.x1 - in.x0, h = in.y1 - in.y0;
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<uint32_t> counts(n), bits(n * 18);
  Imf::FrameBuffer fb;
  auto slice = [&](const std::string& name, char* first, size_t xs) {
    if (!hd.channels().findChannel(name) || hd.channels().findChannel(name)->type != Imf::UINT)
      throw std::runtime_error(path + ": partial render lacks the UINT channel " + name);
    const size_t ys = xs * static_cast<size_t>(w);
    char* base = first - static_cast<ptrdiff_t>(in.x0) * xs - static_cast<ptrdiff_t>(in.y0) * ys;
    fb.insert(name, Imf::Slice(Imf::UINT, base, xs, ys));
  };
  slice("count", reinterpret_cast<char*>(counts.data()), sizeof(uint32_t));
  for (int s = 0; s < 3; ++s)
    for (int c = 0; c < 3; ++c)
      for (int half = 0; half < 2; ++half)
        slice(bits_channel(s, c, half),
              reinterpret_cast<char*>(bits.data() + (s * 3 + c) * 2 + half), sizeof(uint32_t) * 18);
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
  std::vector<Film::Pixel> pixels(n);
  for (size_t i = 0; i < n; ++i) pixels[i] = unpack_pixel(counts, bits, i);
  return pixels;
}

}  // namespace

void write_partial_exr(const std::string& path, const Film& film, const PartialInfo& info) {
  check_crop(path, film, info);
  PartialChannels ch = partial_channels(path, film, info);
  write_file_atomic(path, [&](const std::string& tmp) { write_partial_file(tmp, info, ch); });
}

Partial read_partial_exr(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw std::runtime_error(path + ": no such file");
  if (!Imf::isOpenExrFile(path.c_str())) throw std::runtime_error(path + ": not an OpenEXR file");
  Partial part;
  try {
    Imf::InputFile file(path.c_str());
    part.info = read_partial_info(file.header(), path);
    part.pixels = read_partial_pixels(file, part.info, path);
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).rfind(path, 0) == 0) throw;
    throw std::runtime_error(path + ": cannot read partial render: " + e.what());
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot read partial render: " + e.what());
  }
  return part;
}

}  // namespace caustic
