#include "core/texture.h"

#include <cmath>
#include <filesystem>

#include "core/oiio.h"

namespace caustic {

Color Texture::lookup(Vec2 uv) const {
  if (width <= 0 || height <= 0) return Color(1.0f);
  float x = uv.x * width - 0.5f, y = uv.y * height - 0.5f;
  if (!std::isfinite(x) || !std::isfinite(y)) return texels[0];
  float fx = std::floor(x), fy = std::floor(y);
  float tx = x - fx, ty = y - fy;
  auto wrap = [](long v, int n) {
    long m = v % n;
    return static_cast<int>(m < 0 ? m + n : m);
  };
  long ix = static_cast<long>(fx), iy = static_cast<long>(fy);
  int x0 = wrap(ix, width), x1 = wrap(ix + 1, width), y0 = wrap(iy, height),
      y1 = wrap(iy + 1, height);
  auto at = [&](int i, int j) { return texels[static_cast<size_t>(j) * width + i]; };
  return (at(x0, y0) * (1 - tx) + at(x1, y0) * tx) * (1 - ty) +
         (at(x0, y1) * (1 - tx) + at(x1, y1) * tx) * ty;
}

Color Texture::lookup(Vec2 uv, Vec2 duv_dx, Vec2 duv_dy) const {
  if (!mip_ || !std::isfinite(uv.x) || !std::isfinite(uv.y)) return lookup(uv);
  return mip_->lookup(uv, duv_dx, duv_dy);
}

void Texture::make_filtered() {
  if (mip_ || width <= 0 || height <= 0) return;
  mip_ = oiio().make_texture(name, width, height, texels,
                             std::filesystem::temp_directory_path().string());
}

}  // namespace caustic
