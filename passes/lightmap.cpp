// The lightmap pieces of the passes: atlases and baking with their stats (shared with `caustic
// maps` and `caustic bake`) and the lookups of the lightmap method and of pm's final gather.
#include "passes/lightmap.h"

#include <cstdio>
#include <stdexcept>
#include <string>

#include "core/progress.h"

namespace caustic {

bool wants_lightmaps(Method method, const PhotonMappingOptions& po) {
  return po.lightmaps || reads_lightmaps(method, po.gather_source);
}

Lightmaps prepare_lightmaps(const SceneData& scene, const LightmapOptions& options, Stats& stats,
                            bool quiet) {
  Timer timer;
  Progress progress("lightmap atlas", 1, quiet);
  Lightmaps maps(scene, options);
  progress.finish();
  stats.add_seconds("lightmaps: atlas and texel areas", timer.seconds());
  const LightmapAtlas& a = maps.atlas();
  stats.add("lightmaps.meshes", static_cast<double>(a.meshes.size()), "meshes",
            "lightmaps: meshes");
  stats.add("lightmaps.texels", static_cast<double>(maps.texels()), "texels", "lightmaps: texels");
  stats.add("lightmaps.texels_per_meter", a.texels_per_meter, "texels/m",
            "lightmaps: texel density");
  stats.add("lightmaps.bytes_per_texel", maps.bytes_per_texel(), "bytes",
            "lightmaps: bytes per texel");
  for (const MeshAtlas& m : a.meshes)
    if (!m.note.empty()) {
      stats.add_text("lightmaps.note", m.note, "lightmaps: note");
      if (!quiet) std::fprintf(stderr, "caustic: note: lightmaps: %s\n", m.note.c_str());
    }
  return maps;
}

BakeStats bake_lightmaps(Lightmaps& maps, const PhotonSet& global, Stats& stats) {
  BakeStats b = maps.bake(global.photons, global.hits);
  stats.add_seconds("lightmaps: bake", b.seconds);
  stats.add("lightmaps.photons", static_cast<double>(b.photons), "photons",
            "lightmaps: photons baked");
  if (b.dropped)
    stats.add("lightmaps.dropped", static_cast<double>(b.dropped), "photons",
              "lightmaps: photons dropped");
  return b;
}

std::optional<Color> lightmap_radiance(const Lightmaps& maps, const SurfaceHit& hit,
                                       const Shading& sh, Vec3 wo, LightmapLayer layer) {
  if (sh.bsdf.kind != MaterialKind::Lambertian) return std::nullopt;
  if (is_black(sh.bsdf.color)) return Color();
  return sh.bsdf.color * kInvPi * maps.irradiance(hit.prim, hit.bary.x, hit.bary.y, wo, layer);
}

}  // namespace caustic
