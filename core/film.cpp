#include "core/film.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "core/memory.h"

namespace caustic {

uint64_t Film::bytes_needed(int width, int height, const FilmLayers& l) {
  const uint64_t pixels = static_cast<uint64_t>(width) * static_cast<uint64_t>(height);
  uint64_t per_pixel = sizeof(Pixel);
  if (l.albedo || l.normal || l.depth) per_pixel += sizeof(Aux);
  const int components = l.direct + l.specular + l.caustic + l.indirect + l.cache;
  per_pixel += components * sizeof(Sum) + (l.cache ? sizeof(double) : 0);
  const int channels = 3 + 3 * l.albedo + 3 * l.normal + l.depth + 3 * l.variance + 3 * components;
  per_pixel += 2 * static_cast<uint64_t>(channels) * sizeof(float);  // the image, and the writer's
  return pixels * per_pixel;
}

void Film::check_memory(int width, int height, const FilmLayers& layers) {
  const uint64_t need = bytes_needed(width, height, layers);
  const std::optional<uint64_t> have = available_memory_bytes();
  if (have && need > *have)
    throw std::runtime_error("a " + std::to_string(width) + " x " + std::to_string(height) +
                             " film needs " + bytes_text(need) + " of memory; " +
                             bytes_text(*have) + " are available");
}

Film::Film(int width, int height, FilmLayers layers)
    : width_(width),
      height_(height),
      layers_(layers),
      pixels_(static_cast<size_t>(width) * height) {
  if (layers_.albedo || layers_.normal || layers_.depth) aux_.resize(pixels_.size());
  const bool want[kFilmComponents] = {layers_.direct, layers_.specular, layers_.caustic,
                                      layers_.indirect, layers_.cache};
  for (int i = 0; i < kFilmComponents; ++i)
    if (want[i]) components_[i].resize(pixels_.size());
  if (layers_.cache) cache_records_.resize(pixels_.size());
}

void Film::add_aux(int x, int y, Color albedo, Vec3 normal, float depth) {
  if (aux_.empty()) return;
  Aux& a = aux_[static_cast<size_t>(y) * width_ + x];
  for (int c = 0; c < 3; ++c) {
    a.albedo[c] += albedo[c];
    a.normal[c] += normal[c];
  }
  a.depth += depth;
  a.count += 1;
}

Color Film::value(int x, int y) const {
  const Pixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
  Color c;
  for (int i = 0; i < 3; ++i) {
    double v = p.count > 0 ? p.sum[i] / p.count : 0.0;
    if (splat_paths_ > 0) v += p.splat[i] / splat_paths_;
    c[i] = static_cast<float>(v);
  }
  return c;
}

Color Film::variance_of_mean(int x, int y) const {
  const Pixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
  Color c;
  if (p.count < 2) return c;
  for (int i = 0; i < 3; ++i) {
    double mean = p.sum[i] / p.count;
    double var = (p.sum2[i] - p.count * mean * mean) / (p.count - 1);
    c[i] = static_cast<float>(std::max(var, 0.0) / p.count);
  }
  return c;
}

std::vector<std::string> Film::channel_names() const {
  std::vector<std::string> names = {"R", "G", "B"};
  if (layers_.albedo) names.insert(names.end(), {"albedo.R", "albedo.G", "albedo.B"});
  if (layers_.normal) names.insert(names.end(), {"normal.X", "normal.Y", "normal.Z"});
  if (layers_.depth) names.push_back("depth.Z");
  if (layers_.variance) names.insert(names.end(), {"variance.R", "variance.G", "variance.B"});
  static const char* const kComponentNames[kFilmComponents] = {"direct", "specular", "caustic",
                                                               "indirect", ""};
  for (int i = 0; i + 1 < kFilmComponents; ++i)
    if (!components_[i].empty())
      for (const char* c : {".R", ".G", ".B"}) names.push_back(std::string(kComponentNames[i]) + c);
  if (layers_.cache)
    names.insert(names.end(), {"cache.interpolated", "cache.computed", "cache.records"});
  return names;
}

float* Film::develop_aux(size_t i, float* out) const {
  if (aux_.empty()) return out;  // no albedo, normal or depth layer
  const Aux& a = aux_[i];
  const double inv = a.count ? 1.0 / a.count : 0.0;
  if (layers_.albedo)
    for (int c = 0; c < 3; ++c) *out++ = static_cast<float>(a.albedo[c] * inv);
  if (layers_.normal)
    for (int c = 0; c < 3; ++c) *out++ = static_cast<float>(a.normal[c] * inv);
  if (layers_.depth) *out++ = static_cast<float>(a.depth * inv);
  return out;
}

float* Film::develop_components(size_t i, float* out) const {
  const uint64_t n = pixels_[i].count;
  for (int l = 0; l < kFilmComponents; ++l) {
    if (components_[l].empty()) continue;
    const int channels = l + 1 < kFilmComponents ? 3 : 2;  // cache: two averaged fractions
    for (int c = 0; c < channels; ++c)
      *out++ = n ? static_cast<float>(components_[l][i].v[c] / n) : 0.0f;
  }
  if (layers_.cache) *out++ = static_cast<float>(cache_records_[i]);
  return out;
}

Image Film::develop() const {
  Image img;
  img.width = width_;
  img.height = height_;
  img.channels = channel_names();
  const size_t nc = img.channels.size();
  img.pixels.assign(static_cast<size_t>(width_) * height_ * nc, 0.0f);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const size_t i = static_cast<size_t>(y) * width_ + x;
      float* out = &img.pixels[i * nc];
      const Color v = value(x, y);
      for (int c = 0; c < 3; ++c) *out++ = v[c];
      out = develop_aux(i, out);
      if (layers_.variance) {
        const Color var = variance_of_mean(x, y);
        for (int c = 0; c < 3; ++c) *out++ = var[c];
      }
      develop_components(i, out);
    }
  return img;
}

namespace {

template <typename Reference>
double relative_mse_of(const Film& image, int ref_width, int ref_height, const Reference& ref,
                       float emitter) {
  if (image.width() != ref_width || image.height() != ref_height)
    throw std::invalid_argument("relative_mse: image and reference differ in size");
  double s = 0;
  long long n = 0;
  for (int y = 0; y < ref_height; ++y)
    for (int x = 0; x < ref_width; ++x) {
      const Color b = ref(x, y), v = image.value(x, y);
      if (luminance(b) > emitter) continue;
      ++n;
      for (int c = 0; c < 3; ++c) s += (v[c] - b[c]) * (v[c] - b[c]) / (b[c] * b[c] + 0.01);
    }
  return s / (3.0 * static_cast<double>(std::max(n, 1LL)));
}

}  // namespace

double relative_mse(const Film& image, const Film& reference, float emitter_luminance) {
  return relative_mse_of(
      image, reference.width(), reference.height(),
      [&](int x, int y) { return reference.value(x, y); }, emitter_luminance);
}

double relative_mse(const Film& image, const Image& reference, float emitter_luminance) {
  return relative_mse_of(
      image, reference.width, reference.height, [&](int x, int y) { return reference.rgb(x, y); },
      emitter_luminance);
}

}  // namespace caustic
