// Pictures of photon maps, for looking at what the shooting pass stored: each map's
// radiance estimate seen from the camera, the photons splatted into the image, the shadow
// map's lit/shadowed classification, and PLY point clouds for other tools.
#pragma once

#include <functional>
#include <string>

#include "core/camera.h"
#include "core/film.h"
#include "core/scene.h"
#include "photon/density.h"
#include "photon/photon_map.h"

namespace caustic {

struct ViewOptions {
  int spp = 4;  // jittered camera samples per pixel
  uint64_t seed = 0;
  EstimateOptions estimate;
  int max_specular_depth = 16;  // ideal specular bounces followed from the eye
};

/// The map's radiance estimate at the first non-ideal surface each camera ray reaches,
/// following ideal specular chains (choosing reflection or refraction by Fresnel) and
/// weighting by their throughput: a direct view of what the map stores.
Image view_radiance(const Scene& scene, const PerspectiveCamera& camera, const PhotonMap& map,
                    const ViewOptions& options);

/// Every photon projected into the image where the camera sees it (visible, in front),
/// its power (W) summed per pixel.
Image view_photon_splats(const Scene& scene, const PerspectiveCamera& camera, const PhotonMap& map);

/// Shadow map at the first hit of each pixel's central ray, from its k nearest shadow-map
/// photons: R = fraction of shadow photons, G = fraction of lit photons, B = 0. Pure green
/// is fully lit, pure red fully shadowed, mixed (yellowish) is both (a penumbra or an
/// edge), black is no photon within the radius.
Image view_shadow(const Scene& scene, const PerspectiveCamera& camera, const PhotonMap& shadow,
                  const EstimateOptions& options);

/// Binary little-endian PLY: x y z (float), red green blue (uchar: power scaled so that the
/// 99th percentile of the brightest channel maps to 255), written atomically.
void write_ply(const std::string& path, const PhotonMap& map);

/// Scales an image's RGB so its 99th-percentile channel value becomes 1 (for PNG previews
/// of quantities without a natural display range).
Image normalized_for_display(const Image& image);

}  // namespace caustic
