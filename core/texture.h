// Linear-RGB image textures with bilinear lookup and repeat wrapping (glTF's default).
#pragma once

#include <string>
#include <vector>

#include "core/math.h"

namespace caustic {

struct Texture {
  std::string name;
  int width = 0, height = 0;
  std::vector<Color> texels;  // row-major, row 0 at the top (v = 0), linear RGB

  /// Bilinear lookup at glTF texture coordinates (u right, v down), wrapping with repeat.
  Color lookup(Vec2 uv) const;
};

}  // namespace caustic
