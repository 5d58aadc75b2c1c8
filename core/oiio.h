// OpenImageIO, loaded only where it is used: its library pulls in about 260 shared libraries,
// whose loading costs every process that links it (measured in docs/architecture.md), so the
// `caustic` command does not link it. The plugin libcaustic_oiio.so (oiio/plugin.cpp) links it
// and is opened with dlopen on the first call of oiio(): when an image format other than
// OpenEXR and PNG is written or read, and when a scene has textures (OIIO's TextureSystem).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/film.h"
#include "core/math.h"

namespace caustic {

/// A MIP-mapped texture held by OIIO's TextureSystem: linear RGB, filtered over the footprint
/// (texture-space derivatives) of a lookup.
class OiioTexture {
 public:
  virtual ~OiioTexture() = default;
  /// The filtered value at glTF texture coordinates `uv` (u right, v down, repeat wrapping),
  /// over the footprint spanned by the derivatives duv/dx and duv/dy (0: the finest level,
  /// bilinear).
  virtual Color lookup(Vec2 uv, Vec2 duv_dx, Vec2 duv_dy) const = 0;
};

/// The plugin's functions. Each throws std::runtime_error naming the file on failure.
struct OiioApi {
  static constexpr int kAbi = 2;  // raised whenever this struct (or Image) changes
  int abi = kAbi;
  /// Writes R G B of `image` (channels 0..2) into any format OIIO writes, chosen by the
  /// extension of `path`; display formats (8-bit: png, jpg, ...) get the sRGB curve (clamped),
  /// float formats (tif, hdr, ...) linear values. Metadata become image attributes.
  void (*write)(const std::string& path, const Image& image);
  /// Whether OIIO has a writer for the extension of `path`.
  bool (*can_write)(const std::string& path);
  /// Reads any image OIIO reads: all channels as float (8/16-bit scaled to [0, 1]).
  Image (*read)(const std::string& path);
  /// A MIP-mapped texture made from linear RGB texels (row 0 at the top), kept in a temporary
  /// tiled file under `scratch_dir`.
  std::unique_ptr<OiioTexture> (*make_texture)(const std::string& name, int width, int height,
                                               const std::vector<Color>& texels,
                                               const std::string& scratch_dir);
  /// The OIIO version the plugin was built with ("2.4.7").
  const char* (*version)();
};

/// The loaded plugin (opened once). Throws std::runtime_error with the places looked in when
/// it cannot be found or opened.
const OiioApi& oiio();
/// Whether the plugin has been opened by this process (for measurements and tests).
bool oiio_loaded();

}  // namespace caustic
