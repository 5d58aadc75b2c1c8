// Per-pixel accumulation of samples (sum, sum of squares, count) plus light-tracing splats,
// and optional auxiliary layers (albedo, normal, depth) averaged over the first hits.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/math.h"

namespace caustic {

struct FilmLayers {
  bool albedo = false, normal = false, depth = false, variance = false;
  /// Photon-mapping components (see docs/pm.md): direct + specular + caustic + indirect = the
  /// image; cache: fraction of samples whose indirect light was interpolated from the
  /// irradiance cache, fraction computed by an uncached gather, and cache records per pixel.
  bool direct = false, specular = false, caustic = false, indirect = false, cache = false;
  bool any_component() const { return direct || specular || caustic || indirect || cache; }
};

/// The photon-mapping layers a sample adds to (FilmLayers::direct ... cache).
enum class FilmComponent : uint8_t { Direct, Specular, Caustic, Indirect, Cache };
inline constexpr int kFilmComponents = 5;

/// A finished image: named channels, row-major, top row first.
struct Image {
  int width = 0, height = 0;
  std::vector<std::string> channels;  // e.g. R G B albedo.R ...
  std::vector<float> pixels;          // width * height * channels.size()
  /// Named texts that describe the image (caustic:method, caustic:version, ...): written as
  /// string attributes of the EXR header (and as metadata in other formats), read back.
  using Metadata = std::vector<std::pair<std::string, std::string>>;
  Metadata metadata;
  /// Read from a file that stores floating-point values (OpenEXR, Radiance HDR, float TIFF):
  /// radiance as rendered, not an 8- or 16-bit display-referred picture.
  bool floating_point = false;
  float at(int x, int y, int c) const {
    return pixels[(static_cast<size_t>(y) * width + x) * channels.size() + c];
  }
  Color rgb(int x, int y) const { return {at(x, y, 0), at(x, y, 1), at(x, y, 2)}; }
};

class Film {
 public:
  Film(int width, int height, FilmLayers layers = {});

  int width() const { return width_; }
  int height() const { return height_; }
  const FilmLayers& layers() const { return layers_; }

  /// A sample of radiance that fell in pixel (x, y). Not thread-safe per pixel: callers own
  /// disjoint tiles.
  void add(int x, int y, Color radiance) {
    Pixel& px = pixels_[static_cast<size_t>(y) * width_ + x];
    for (int c = 0; c < 3; ++c) {
      px.sum[c] += radiance[c];
      px.sum2[c] += static_cast<double>(radiance[c]) * radiance[c];
    }
    px.count += 1;
  }
  void add_aux(int x, int y, Color albedo, Vec3 normal, float depth);
  /// Light-tracing splat (already weighted); merged deterministically by the caller.
  void splat(int x, int y, Color value) {
    Pixel& px = pixels_[static_cast<size_t>(y) * width_ + x];
    for (int c = 0; c < 3; ++c) px.splat[c] += value[c];
  }
  /// A sample's share of a component layer; averaged over the pixel's sample count like the
  /// image. No-op unless the layer was requested.
  void add_component(int x, int y, FilmComponent layer, Color value) {
    auto& v = components_[static_cast<int>(layer)];
    if (v.empty()) return;
    Sum& s = v[static_cast<size_t>(y) * width_ + x];
    for (int c = 0; c < 3; ++c) s.v[c] += value[c];
  }
  /// Counts one irradiance-cache record in pixel (x, y) (the cache layer's third channel,
  /// not averaged).
  void add_cache_record(int x, int y) {
    if (!cache_records_.empty()) cache_records_[static_cast<size_t>(y) * width_ + x] += 1;
  }
  /// Splats count as the sum over `light_paths` paths: pixel = splat_sum / light_paths.
  void set_splat_scale(double light_paths) { splat_paths_ = light_paths; }
  /// Samples per pixel taken by light tracing, for the variance layer of splat-only films.
  uint64_t samples(int x, int y) const {
    return pixels_[static_cast<size_t>(y) * width_ + x].count;
  }

  /// Bytes a film of this size and these layers needs, with the image develop() makes and
  /// the copy an image writer keeps.
  static uint64_t bytes_needed(int width, int height, const FilmLayers& layers);
  /// Throws std::runtime_error ("a 16384 x 16384 film needs 30.1 GB of memory; 23.5 GB are
  /// available") when bytes_needed exceeds the memory available (core/memory.h).
  static void check_memory(int width, int height, const FilmLayers& layers);

  /// A pixel's accumulators, as a partial render stores them exactly and `caustic merge`
  /// adds them back (core/partial.h).
  struct Pixel {
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0}, splat[3] = {0, 0, 0};
    uint64_t count = 0;
  };
  const Pixel& pixel(int x, int y) const { return pixels_[static_cast<size_t>(y) * width_ + x]; }
  /// Adds another film's accumulators of the same pixel (a part of a split render).
  void add_pixel(int x, int y, const Pixel& p) {
    Pixel& px = pixels_[static_cast<size_t>(y) * width_ + x];
    for (int c = 0; c < 3; ++c) {
      px.sum[c] += p.sum[c];
      px.sum2[c] += p.sum2[c];
      px.splat[c] += p.splat[c];
    }
    px.count += p.count;
  }
  double splat_paths() const { return splat_paths_; }

  Color value(int x, int y) const;
  /// Variance of the pixel's mean (sample variance / count), per channel.
  Color variance_of_mean(int x, int y) const;
  Image develop() const;

 private:
  std::vector<std::string> channel_names() const;  // develop()'s channels, in order
  /// Pixel i's averaged albedo, normal and depth channels, and its photon-mapping component
  /// channels, written from `out` on in develop()'s order; each returns the end of what it
  /// wrote.
  float* develop_aux(size_t i, float* out) const;
  float* develop_components(size_t i, float* out) const;
  struct Aux {
    double albedo[3] = {0, 0, 0}, normal[3] = {0, 0, 0}, depth = 0;
    uint64_t count = 0;
  };
  struct Sum {
    double v[3] = {0, 0, 0};
  };
  int width_, height_;
  FilmLayers layers_;
  std::vector<Sum> components_[kFilmComponents];  // empty unless requested
  std::vector<double> cache_records_;
  std::vector<Pixel> pixels_;
  std::vector<Aux> aux_;
  double splat_paths_ = 0;
};

/// Relative MSE of `image` against `reference` (same size): the mean over pixels and
/// channels of (x - r)^2 / (r^2 + 0.01), leaving out the pixels whose reference luminance
/// exceeds `emitter_luminance` (those that see an emitter: equal in any two methods up to
/// antialiasing noise, they would swamp the rest). Throws std::invalid_argument on a size
/// mismatch.
double relative_mse(const Film& image, const Film& reference, float emitter_luminance = 1.5f);
double relative_mse(const Film& image, const Image& reference, float emitter_luminance = 1.5f);

}  // namespace caustic
