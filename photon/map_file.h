// Photon-map files (`caustic maps --save`, `caustic render --load-maps`; docs/farm.md): the
// shot photons of the global, caustic and shadow maps, in emission order, with the options
// they were shot with, so that a farm shoots once and every node gathers. The kD-trees and
// the radiance photons are rebuilt from them on loading: both are deterministic functions of
// the photon arrays, so a render with loaded maps equals the render that shot them bit for bit.
//
// Layout (little-endian): the magic "CAUSTMAP", a u32 format version, a fixed header (scene
// digest, shooting options, per-map target, emitted and stored counts, the payload's FNV-1a
// checksum, then the header's own checksum), and the payload: the 32-byte photon records of
// the global, caustic and shadow maps, one after the other.
#pragma once

#include <cstdint>
#include <string>

#include "photon/shoot.h"

namespace caustic {

inline constexpr uint32_t kMapFileVersion = 1;

struct MapFile {
  uint64_t scene = 0;  // scene_digest(data, false): cameras do not shape photon maps
  ShootOptions shoot;  // what they were shot with (quiet and record_hits are not stored)
  PhotonSet global, caustic, shadow;  // photons and emitted counts (not hits, seconds, notes)
  uint64_t checksum = 0;              // the payload's checksum (set by write and read)
};

/// Writes `maps` atomically; returns the payload checksum. Throws std::runtime_error.
uint64_t write_map_file(const std::string& path, const MapFile& maps);
/// Reads a map file; throws std::runtime_error naming `path` and what is wrong with it (not
/// a map file, another version, truncated, corrupt).
MapFile read_map_file(const std::string& path);

}  // namespace caustic
