// Image files: OpenEXR through the OpenEXR library, PNG (and reading JPEG, HDR, ...) through
// stb_image, every other format OpenImageIO knows (TIFF, ...) through its plugin (core/oiio.h),
// loaded only then. Writes are atomic: a temporary file in the same folder, renamed over the
// destination only when complete, so no partial output is ever left.
#pragma once

#include <functional>
#include <string>

#include "core/film.h"

namespace caustic {

/// 32-bit float, linear, all channels (R G B first, then layers). Throws std::runtime_error.
void write_exr(const std::string& path, const Image& image);
/// 8-bit sRGB preview of R G B (clamped), for looking at, never for measuring.
void write_png(const std::string& path, const Image& image);
/// Writes `image` in the format its extension names: .exr (all channels, as write_exr), .png
/// (as write_png), anything else OpenImageIO writes (R G B; 8-bit formats such as .jpg get the
/// sRGB curve, float formats such as .tif and .hdr linear values). Throws std::runtime_error.
void write_image(const std::string& path, const Image& image);
/// Whether write_image can write files named like `path` (by extension; may load the plugin).
bool can_write_image(const std::string& path);
/// Reads an image of any format OpenEXR, stb_image or OpenImageIO reads (all channels as float;
/// R G B A first, then each layer's channels, so that Image::rgb is channels 0..2; 8/16-bit
/// files scaled to [0, 1], no transfer curve undone; grey files as R = G = B). Throws
/// std::runtime_error.
Image read_image(const std::string& path);
/// Runs write(tmp) on a temporary file beside `path`, then renames it over `path`; on any
/// failure the temporary file is removed and the error (std::runtime_error) names `path`.
void write_file_atomic(const std::string& path,
                       const std::function<void(const std::string& tmp)>& write);
/// sRGB transfer curve of a linear value in [0, 1].
float linear_to_srgb(float v);

}  // namespace caustic
