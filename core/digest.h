// Digests that tell whether two files or runs belong together: FNV-1a (64 bit) over bytes,
// and a scene's digest over everything that shapes its light (geometry, materials, textures,
// lights, background; cameras optionally), so that a partial render or a photon-map file
// made from another scene is refused. Not cryptographic: they catch mistakes, not attacks.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

#include "core/scene_data.h"

namespace caustic {

class Fnv64 {
 public:
  void bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 0x100000001b3ull;
    }
  }
  template <typename T>
  void value(const T& v) {  // for arithmetic values only (no padding)
    static_assert(std::is_arithmetic_v<T> || std::is_enum_v<T>);
    bytes(&v, sizeof v);
  }
  void text(std::string_view s) {
    value(static_cast<uint64_t>(s.size()));
    bytes(s.data(), s.size());
  }
  uint64_t digest() const { return h_; }

 private:
  uint64_t h_ = 0xcbf29ce484222325ull;
};

/// The scene's digest; with `cameras` false it leaves the cameras out (photon maps do not
/// depend on them).
uint64_t scene_digest(const SceneData& scene, bool cameras = true);
/// 16 lower-case hex digits.
std::string hex64(uint64_t v);

}  // namespace caustic
