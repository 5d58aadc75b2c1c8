// Jensen's shadow-photon vote: near a point, do the shadow map's photons agree that the
// point is lit (only lit photons) or in shadow (only shadow photons)? Where they agree the
// shadow ray can be skipped; elsewhere it must be traced. Used by the gathering pass and by
// the scene analysis (which measures how often the vote would save a shadow ray).
#pragma once

#include <cstdint>

#include "core/math.h"
#include "photon/photon_map.h"

namespace caustic {

enum class ShadowVote : uint8_t { Undecided, Lit, Shadowed };

/// The vote of the k (at most 64) nearest shadow-map photons within max_radius (metres)
/// whose surface faces n and that arrived from n's side. Undecided when none is found or
/// lit and shadow photons are mixed.
ShadowVote shadow_vote(const PhotonMap& shadow_map, Vec3 p, Vec3 n, uint32_t k, float max_radius);

}  // namespace caustic
