// The renderable scene: triangles in an Embree BVH, materials, textures, lights, background.
#pragma once

#include <embree3/rtcore.h>

#include <cmath>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <utility>

#include "core/bsdf.h"
#include "core/lights.h"
#include "core/scene_data.h"

namespace caustic {

/// A ray's hit on a triangle, with everything shading needs.
struct SurfaceHit {
  Vec3 p;        // hit point, from barycentrics (not o + t d)
  Vec3 p_error;  // conservative absolute error bound of p, per axis
  Vec3 ng;       // geometric normal, counter-clockwise winding, unit
  Vec3 ns;       // shading normal, unit, on the same side as ng
  Vec2 uv;
  Vec2 bary;  // barycentrics (b1, b2) of p on triangle prim: p = (1-b1-b2) v0 + b1 v1 + b2 v2
  float t = 0;
  uint32_t prim = 0;
  uint32_t material = 0;
};

/// The hits of up to 16 rays (two packets) as structure of arrays (lane k = ray k), as the
/// path tracer keeps them: what SurfaceHit holds, with the isotropic error bound as one number.
struct HitLanes {
  static constexpr size_t kLanes = 16;
  alignas(16) float px[kLanes], py[kLanes], pz[kLanes], err[kLanes];
  alignas(16) float ngx[kLanes], ngy[kLanes], ngz[kLanes], nsx[kLanes], nsy[kLanes], nsz[kLanes];
  alignas(16) float u[kLanes], v[kLanes], b1[kLanes], b2[kLanes], t[kLanes];
  uint32_t prim[kLanes], material[kLanes];
  uint32_t valid = 0;  // bit k: lane k holds a hit

  SurfaceHit get(size_t k) const;
  /// Lane k := h (whose error bound must be isotropic, as Scene's hits are).
  void set(size_t k, const SurfaceHit& h);
};

/// Per-triangle data precomputed once, so that shading touches one cache line per hit.
struct TriangleData {
  Vec3 p0, e1, e2;  // p1 = p0 + e1, p2 = p0 + e2
  Vec3 ng;          // unit geometric normal
  float area = 0;
  uint32_t material = 0;
  uint32_t v[3];
  bool has_normals = false;  // vertex normals to interpolate (false when all three equal ng)
  bool has_uvs = false;
  bool has_colors = false;  // COLOR_0 multiplies the base colour
};

/// Spawns rays off surfaces without self-intersection or leaks at any scene scale: the
/// origin moves along the geometric normal (to the side of `w`) by the hit point's
/// floating-point error bound, widened by the rounding of that move itself.
inline Vec3 offset_ray_origin(Vec3 p, Vec3 p_error, Vec3 ng, Vec3 w);

/// Fills an Embree ray from a ray (tnear 0, tfar = tmax, all masks on).
void fill_ray(RTCRay& r, const Ray& ray);
/// Fills an Embree 8-ray packet from up to 8 rays (tnear 0, tfar = tmax, all masks on) and its
/// valid mask (-1 for each given ray, 0 for the lanes left over, which repeat ray 0).
void fill_ray8(RTCRay8& packet, int valid[8], std::span<const Ray> rays);

/// How Embree traverses the BVH and intersects triangles.
///  - Robust (the default): RTC_SCENE_FLAG_ROBUST, conservative box tests and a watertight
///    triangle test; a ray through an edge two triangles share hits one of them.
///  - Fast: Embree's default mode, as Mitsuba 3 configures it. Rays cost about 20 % less
///    (bench_rays), but some rays through a shared edge pass between its two triangles. See
///    docs/architecture.md for measured leak rates.
enum class Traversal { Robust, Fast };
Traversal parse_traversal(
    std::string_view name);  // "robust" | "fast"; throws std::invalid_argument
std::string_view traversal_name(Traversal t);

class Scene {
 public:
  explicit Scene(SceneData data, Traversal traversal = Traversal::Robust);
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  std::optional<SurfaceHit> intersect(const Ray& ray) const;
  /// Closest hits of up to kPacketSize rays traced together as one packet (rtcIntersect8):
  /// for camera rays of neighbouring samples (coherent) about 3.4x cheaper per ray than
  /// intersect(), for bounce rays of different paths (incoherent) about 1.25x. hits[i]
  /// receives ray i's hit: the one intersect(rays[i]) finds, up to the last bits of t and the
  /// barycentrics (Embree's packet kernel is not its single-ray one). One ray goes through
  /// intersect().
  static constexpr size_t kPacketSize = 8;
  void intersect_packet(std::span<const Ray> rays, std::span<std::optional<SurfaceHit>> hits,
                        bool coherent = true) const;
  /// intersect_packet on rays already in Embree's packet layout, for the lanes in `mask`
  /// (their tnear, mask, flags and time set by the caller), writing the hit of packet lane k to
  /// lane first + k of `hits` (the lanes of rays not traced are left as they are).
  void intersect_lanes(RTCRayHit8& rays, uint32_t mask, HitLanes& hits, bool coherent,
                       size_t first = 0) const;
  /// occluded() for the rays of an Embree packet (rtcOccluded8, incoherent), lanes in `mask`
  /// (their tnear, mask, flags and time set by the caller, e.g. by fill_ray8). Bit k of the
  /// result: lane k is blocked.
  uint32_t occluded_lanes(RTCRay8& rays, uint32_t mask) const;
  /// For tests: packets are traced ray by ray (rtcIntersect1 / rtcOccluded1), so that a
  /// packet's hits are exactly those of intersect() and occluded().
  void set_single_ray_lanes(bool on) { single_ray_lanes_ = on; }
  /// True when anything blocks the open segment of `ray` in (0, ray.tmax).
  bool occluded(const Ray& ray) const;
  /// Ray from a surface point in direction w.
  static Ray spawn(const SurfaceHit& hit, Vec3 w);
  /// Shadow ray from a surface point to a point, stopping just short of it. When the target
  /// lies on a surface, give its normal and error bound: the end is then moved off that
  /// surface too (otherwise grazing rays can hit the target's own triangle).
  static Ray spawn_to(const SurfaceHit& hit, Vec3 target, Vec3 target_n = {},
                      float target_error = 0);
  static Ray spawn_to(const SurfaceHit& hit, const SurfaceHit& target) {
    return spawn_to(hit, target.p, target.ng, target.p_error.x);
  }

  Bsdf bsdf(const SurfaceHit& hit) const;
  /// From now on, texture lookups are filtered over a pixel's footprint at the hit (OIIO's
  /// MIP-mapped anisotropic filter; docs/textures.md): the footprint of a pixel of `camera`
  /// (an image `height` pixels high) at the hit point as the camera sees it, the approximation
  /// pbrt-v4 makes for every ray, scaled by max(1/8, 1/sqrt(spp)) since the pixel's samples
  /// integrate over the pixel too. Builds the MIP-mapped textures (loading the OpenImageIO
  /// plugin) when the scene has textures; without it, lookups are bilinear at the finest level.
  /// Throws std::runtime_error when the textures cannot be made.
  void filter_textures(const Camera& camera, int height, uint64_t spp);
  /// The texture-space derivatives (duv/dx, duv/dy) of a pixel's footprint at `hit`, as
  /// filter_textures defines it; zero before it is called or without TEXCOORD_0.
  std::pair<Vec2, Vec2> uv_footprint(const SurfaceHit& hit) const;
  /// What shading reads of a material, resolved once: its BSDF without texture, its
  /// emission (zero when it emits nothing), its base-colour texture (-1: none) and whether any
  /// of its textures (base colour, metallic-roughness) varies over the surface.
  struct ShadingMaterial {
    Bsdf bsdf;
    Color emission;
    int texture = -1;
    bool textured = false;
    int normal_texture = -1;  // shading normals from a normal map (-1: none)
  };
  const ShadingMaterial& shading_material(uint32_t material) const { return shading_[material]; }
  /// Whether a hit on `prim` with material `material` needs bsdf() (a texture to look up, or
  /// vertex colours); when not, its BSDF is shading_material(material).bsdf.
  bool textured(uint32_t material, uint32_t prim) const {
    return (shading_[material].textured && tris_[prim].has_uvs) || tris_[prim].has_colors;
  }
  /// Emitted radiance leaving the hit point toward wo (front face only).
  Color emitted(const SurfaceHit& hit, Vec3 wo) const { return emitted(hit.material, hit.ng, wo); }
  /// The same from a hit's material and geometric normal.
  Color emitted(uint32_t material, Vec3 ng, Vec3 wo) const {
    const Color& le = shading_[material].emission;
    if (is_black(le) || dot(wo, ng) <= 0) return {};
    return le;
  }

  const SceneData& data() const { return data_; }
  const std::vector<TriangleData>& triangles() const { return tris_; }
  const LightSet& lights() const { return *lights_; }
  const Bounds& bounds() const { return bounds_; }
  Color background() const { return data_.background; }
  RTCScene embree_scene() const { return rtc_scene_; }
  static RTCDevice device();

 private:
  /// The hit record of a ray that hit triangle prim at barycentrics (b1, b2), distance t,
  /// written where it is to be kept (a copy of a record just written, read back in wider
  /// pieces than it was written in, stalls store forwarding).
  void fill_hit(SurfaceHit& h, uint32_t prim, float b1, float b2, float t) const;
  /// The shading normal of a hit on a normal-mapped material (glTF's tangent space, the
  /// tangent along the triangle's TEXCOORD_0 u, the bitangent along -v), on ng's side.
  Vec3 normal_mapped(const SurfaceHit& h) const;
  /// normal_mapped for the lanes of `mask` (packet lane k = hits lane first + k) that hit.
  void normal_map_lanes(uint32_t mask, HitLanes& h, size_t first) const;
  /// The one way packets are traced: the lanes in `mask` of rh (hit records reset first), a
  /// lone ray through rtcIntersect1 as intersect() does, else rtcIntersect8.
  void trace_lanes(RTCRayHit8& rh, uint32_t mask, bool coherent) const;
  /// fill_hit for the lanes of `mask` that hit something (Embree's hit records in rh), four
  /// lanes at a time; lanes that missed lose their valid bit, lanes outside `mask` are kept.
  void fill_hits(const RTCRayHit8& rh, uint32_t mask, HitLanes& hits, size_t first) const;

  /// What hit reconstruction reads of a triangle, in one 64-byte record (one cache line):
  /// its three vertices, unit normal, vertex indices and material, with the two flags of
  /// TriangleData in the material word's top bits.
  struct alignas(64) HitTriangle {
    Vec3 p0, p1, p2, ng;
    uint32_t v[3] = {0, 0, 0};
    uint32_t material_flags = 0;
    static constexpr uint32_t kHasNormals = 1u << 31, kHasUvs = 1u << 30;
    uint32_t material() const { return material_flags & ~(kHasNormals | kHasUvs); }
  };
  static_assert(sizeof(HitTriangle) == 64);

  SceneData data_;
  std::vector<TriangleData> tris_;
  std::vector<HitTriangle> hit_tris_;
  std::vector<ShadingMaterial> shading_;
  std::unique_ptr<LightSet> lights_;
  Bounds bounds_;
  RTCScene rtc_scene_ = nullptr;
  bool single_ray_lanes_ = false;
  bool normal_maps_ = false;  // some material has a normal texture
  struct Footprint {
    Vec3 eye, right, up;  // camera position; image axes scaled to a pixel at unit distance
  };
  std::optional<Footprint> footprint_;
};

// ---- inline definitions (on every path vertex) ---------------------------------------

inline Vec3 offset_ray_origin(Vec3 p, Vec3 p_error, Vec3 ng, Vec3 w) {
  // Rounding p + offset moves coordinate i by at most half an ulp, 2^-24 (|p_i| + |offset_i|),
  // so at most 2^-24 (dot(|ng|, |p|) + 1.8 d) along ng. Widening the offset by twice that
  // (2^-23 dot(|ng|, |p|), and 2^-21 of itself, which also covers the rounding of these
  // products) leaves the rounded origin more than the error bound p_error away from the
  // surface on w's side, without stepping each coordinate by an ulp.
  const Vec3 an = vabs(ng);
  float d = (dot(an, p_error) + dot(an, vabs(p)) * 0x1p-23f) * (1 + 0x1p-21f);
  if (dot(w, ng) < 0) d = -d;
  return p + ng * d;
}

inline Ray Scene::spawn(const SurfaceHit& hit, Vec3 w) {
  return {offset_ray_origin(hit.p, hit.p_error, hit.ng, w), w, kInf};
}

inline Ray Scene::spawn_to(const SurfaceHit& hit, Vec3 target, Vec3 target_n, float target_error) {
  Vec3 o = offset_ray_origin(hit.p, hit.p_error, hit.ng, target - hit.p);
  if (target_error > 0)
    target = offset_ray_origin(target, Vec3(target_error), target_n, o - target);
  Vec3 d = target - o;
  float len = length(d);
  if (!(len > 0)) return {o, hit.ng, 0};
  return {o, d / len, len * (1 - 1e-4f)};
}

}  // namespace caustic
