#include "core/camera.h"

#include <cmath>

namespace caustic {

PerspectiveCamera::PerspectiveCamera(const Camera& camera, int width, int height)
    : cam_(camera), width_(width), height_(height) {
  tan_y_ = std::tan(0.5f * cam_.yfov);
  tan_x_ = tan_y_ * static_cast<float>(width) / static_cast<float>(height);
  x_scale_ = 2 * tan_x_ / static_cast<float>(width_);
  y_scale_ = 2 * tan_y_ / static_cast<float>(height_);
  pixel_area_ = x_scale_ * y_scale_;
}

std::optional<CameraConnection> PerspectiveCamera::connect(Vec3 p) const {
  Vec3 d = cam_.position - p;
  float dist2 = length_squared(d);
  if (!(dist2 > 0)) return std::nullopt;
  float dist = std::sqrt(dist2);
  Vec3 to_p = -d / dist;
  float cz = dot(to_p, cam_.forward);
  if (cz <= 1e-7f) return std::nullopt;
  float x = dot(to_p, cam_.right) / cz, y = dot(to_p, cam_.up) / cz;
  Vec2 raster{(x / tan_x_ + 1) * 0.5f * width_, (1 - y / tan_y_) * 0.5f * height_};
  if (!(raster.x >= 0 && raster.x < width_ && raster.y >= 0 && raster.y < height_))
    return std::nullopt;
  CameraConnection c;
  c.raster = raster;
  c.wi = d / dist;
  c.dist = dist;
  // pixel = (1/A_pix) * integral of L over the pixel on the unit plane; dA_plane =
  // dω / cos^3, dω = cos_surface dA / r^2 (cos_surface is in the BSDF's eval).
  c.importance = 1.0f / (pixel_area_ * cz * cz * cz * dist2);
  return c;
}

float PerspectiveCamera::pdf_direction(Vec3 w) const {
  const float cz = dot(w, cam_.forward);
  if (!(cz > 1e-7f)) return 0;
  const float x = dot(w, cam_.right) / cz, y = dot(w, cam_.up) / cz;
  if (!(std::fabs(x) <= tan_x_ && std::fabs(y) <= tan_y_)) return 0;
  return 1.0f / (4 * tan_x_ * tan_y_ * cz * cz * cz);
}

}  // namespace caustic
