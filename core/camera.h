// Pinhole perspective camera following glTF: looks down -Z, +Y up, +X right; pixel (0,0) is
// the top left. The image plane sits at distance 1; a pixel's value is the average radiance
// over its area on that plane (box filter).
#pragma once

#include <optional>

#include "core/scene_data.h"

namespace caustic {

/// A connection from a scene point to the camera, for light tracing.
struct CameraConnection {
  Vec2 raster;  // continuous pixel coordinates
  Vec3 wi;      // unit direction from the scene point toward the camera
  float dist = 0;
  /// Importance factor: a light path's flux times f * |cos| at the point, times this factor,
  /// is its contribution to the pixel (before division by the number of light paths).
  float importance = 0;
};

class PerspectiveCamera {
 public:
  PerspectiveCamera(const Camera& camera, int width, int height);

  int width() const { return width_; }
  int height() const { return height_; }
  Vec3 position() const { return cam_.position; }
  const Camera& camera() const { return cam_; }

  /// Primary ray through continuous raster position (x right, y down), unit direction.
  Ray generate(Vec2 raster) const {
    const float x = raster.x * x_scale_ - tan_x_;
    const float y = tan_y_ - raster.y * y_scale_;
    return {cam_.position, normalize(cam_.right * x + cam_.up * y + cam_.forward), kInf};
  }
  /// Projects a point into the image; nullopt when it lies behind or outside the image.
  std::optional<CameraConnection> connect(Vec3 p) const;
  /// Solid-angle density of generate()'s direction w for a raster position uniform over the
  /// whole image: 1 / (A cos^3 theta), A the image's area on the plane at distance 1; 0 outside
  /// the image. The bidirectional methods weigh their camera strategies with it.
  float pdf_direction(Vec3 w) const;

 private:
  Camera cam_;
  int width_, height_;
  float tan_x_, tan_y_;
  float x_scale_, y_scale_;  // image-plane units per pixel (2 tan / resolution)
  float pixel_area_;         // on the plane at distance 1
};

}  // namespace caustic
