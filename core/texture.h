// Linear-RGB image textures (glTF's repeat wrapping): a bilinear lookup of the finest level, and
// a lookup filtered over a footprint through OpenImageIO's TextureSystem (MIP-mapped,
// anisotropic), made by make_filtered() from the same texels.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/math.h"

namespace caustic {

class OiioTexture;

struct Texture {
  std::string name;
  int width = 0, height = 0;
  std::vector<Color> texels;  // row-major, row 0 at the top (v = 0), linear RGB

  /// Bilinear lookup at glTF texture coordinates (u right, v down), wrapping with repeat.
  Color lookup(Vec2 uv) const;
  /// The texture filtered over the footprint spanned by the texture-space derivatives duv/dx
  /// and duv/dy (OIIO's MIP-mapped, anisotropic filter); lookup(uv) until make_filtered().
  Color lookup(Vec2 uv, Vec2 duv_dx, Vec2 duv_dy) const;
  /// Builds the MIP-mapped copy in OIIO's TextureSystem (loads the OpenImageIO plugin).
  /// Throws std::runtime_error when it cannot.
  void make_filtered();
  bool filtered() const { return mip_ != nullptr; }

 private:
  std::shared_ptr<const OiioTexture> mip_;
};

}  // namespace caustic
