// Partial renders (docs/farm.md): one part of a frame split by pixel window (crop) or by
// sample range, written as an OpenEXR file whose display window is the whole frame and whose
// data window is the crop. Besides a viewable R G B mean (and variance.*, when asked), it
// holds what an exact merge needs: each pixel's sample count (`count`, UINT) and its double
// accumulators (sum, sum of squares, light-tracing splats) bit for bit, each double as two
// UINT channels (`sum.R.hi` / `sum.R.lo`, ...). The header says where the part belongs:
// scene digest, method, seed, the image-shaping flags, the sample range of the total (and for
// progressive pm the photon-pass range).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/film.h"

namespace caustic {

struct PartialInfo {
  int width = 0, height = 0;           // the whole frame (display window)
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // the crop [x0, x1) x [y0, y1) (data window)
  uint64_t sample_begin = 0, sample_end = 0, samples_total = 0;  // samples [begin, end) of total
  /// Progressive pm (passes_total > 1): photon passes [begin, end) of total, pass i holding
  /// samples [i n, (i + 1) n) of n = samples_total / passes_total per pass; 0, 0, 0 otherwise.
  uint64_t pass_begin = 0, pass_end = 0, passes_total = 0;
  std::string scene;   // scene digest (core/digest.h), hex
  std::string method;  // method name
  uint64_t seed = 0;
  std::string flags;       // the flags that shape the image, canonical (sorted name=value)
  double splat_paths = 0;  // light-tracing paths behind the splats (Film::splat_paths)
  bool variance = false;   // the whole render asked for the variance layer
};

struct Partial {
  PartialInfo info;
  std::vector<Film::Pixel> pixels;  // the crop's pixels, row-major
};

inline constexpr int kPartialFormatVersion = 1;

/// Writes the crop of `film` (a whole-frame film) atomically. Throws std::runtime_error.
void write_partial_exr(const std::string& path, const Film& film, const PartialInfo& info);
/// Reads a partial render; throws std::runtime_error naming `path` for a file that is not one
/// (no caustic.partial attribute, another format version, missing channels, truncated).
Partial read_partial_exr(const std::string& path);

}  // namespace caustic
