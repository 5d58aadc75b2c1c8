// The photon record shared by the shooting pass and the maps: 32 bytes, position first (the
// kD-tree reads positions in place with a 32-byte stride).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/math.h"

namespace caustic {

/// Octahedral encoding of a unit vector into two 16-bit fixed-point numbers (error < 0.01°).
struct Oct16 {
  int16_t u = 0, v = 0;
  static Oct16 encode(Vec3 n) {
    float l1 = std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z);
    if (!(l1 > 0)) return {};
    float x = n.x / l1, y = n.y / l1;
    if (n.z < 0) {
      float ox = (1 - std::fabs(y)) * (x >= 0 ? 1.0f : -1.0f);
      float oy = (1 - std::fabs(x)) * (y >= 0 ? 1.0f : -1.0f);
      x = ox;
      y = oy;
    }
    auto q = [](float f) {
      return static_cast<int16_t>(std::lround(clamp(f, -1.0f, 1.0f) * 32767.0f));
    };
    return {q(x), q(y)};
  }
  /// The direction before normalisation (length in [1/sqrt(3), 1]): enough for sign tests.
  Vec3 decode_unnormalized() const {
    float x = u * (1 / 32767.0f), y = v * (1 / 32767.0f);
    float z = 1 - std::fabs(x) - std::fabs(y);
    if (z < 0) {
      float ox = (1 - std::fabs(y)) * (x >= 0 ? 1.0f : -1.0f);
      float oy = (1 - std::fabs(x)) * (y >= 0 ? 1.0f : -1.0f);
      x = ox;
      y = oy;
    }
    return {x, y, z};
  }
  Vec3 decode() const { return normalize(decode_unnormalized()); }
};

/// Bits of Photon::flags.
namespace photon_flags {
inline constexpr uint8_t kDirect = 1 << 0;   // first surface hit from the light (path L D)
inline constexpr uint8_t kCaustic = 1 << 1;  // path L S+ D
inline constexpr uint8_t kShadow = 1 << 2;   // shadow photon (shadow map only)
inline constexpr uint8_t kLit = 1 << 3;      // lit photon: first hit of a shadow-map ray
}  // namespace photon_flags

struct Photon {
  Vec3 position;                 // 12 bytes
  Color power;                   // 12 bytes: flux in W carried by this photon
  Oct16 direction;               // 4 bytes: unit direction toward where the photon came from
  int8_t normal[2] = {0, 0};     // 2 bytes: octahedral surface normal (8-bit; for rejection tests)
  uint8_t flags = 0;             // photon_flags
  uint8_t specular_bounces = 0;  // ideal specular bounces on the path so far (saturates at 255)

  Vec3 incoming() const { return direction.decode(); }
  /// The 8-bit normal widened to the 16-bit encoding.
  Oct16 normal_oct() const {
    return {static_cast<int16_t>(normal[0] * 258), static_cast<int16_t>(normal[1] * 258)};
  }
  Vec3 surface_normal() const { return normal_oct().decode(); }
  void set_normal(Vec3 n) {
    Oct16 o = Oct16::encode(n);
    normal[0] = static_cast<int8_t>(std::lround(o.u / 258.0f));
    normal[1] = static_cast<int8_t>(std::lround(o.v / 258.0f));
  }
};
static_assert(sizeof(Photon) == 32, "a photon is 32 bytes");

}  // namespace caustic
