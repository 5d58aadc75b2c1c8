// Image files through OpenImageIO. Writes are atomic: a temporary file in the same folder,
// renamed over the destination only when complete, so no partial output is ever left.
#pragma once

#include <string>

#include "core/film.h"

namespace caustic {

/// 32-bit float, linear, all channels (R G B first, then layers). Throws std::runtime_error.
void write_exr(const std::string& path, const Image& image);
/// 8-bit sRGB preview of R G B (clamped), for looking at, never for measuring.
void write_png(const std::string& path, const Image& image);
/// Reads an image (all channels as float). Throws std::runtime_error.
Image read_image(const std::string& path);
/// sRGB transfer curve of a linear value in [0, 1].
float linear_to_srgb(float v);

}  // namespace caustic
