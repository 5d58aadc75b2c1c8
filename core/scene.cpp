#include "core/scene.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "core/simd.h"

namespace caustic {

namespace {

void embree_error(void*, RTCError code, const char* str) {
  std::fprintf(stderr, "caustic: error: embree: %s (code %d)\n", str ? str : "",
               static_cast<int>(code));
}

Scene::ShadingMaterial shading_of(const Material& m) {
  return {Bsdf::from_material(m), m.is_emissive() ? m.emission : Color(), m.base_color_texture,
          m.base_color_texture >= 0 || m.metallic_roughness_texture >= 0, m.normal_texture};
}

constexpr float gamma_bound(int n) {
  constexpr float eps = std::numeric_limits<float>::epsilon() * 0.5f;
  return (n * eps) / (1 - n * eps);
}

/// Triangle t's precomputed shading data.
TriangleData triangle_data(const SceneData& data, const Triangle& t) {
  TriangleData d;
  d.p0 = data.positions[t.v[0]];
  d.e1 = data.positions[t.v[1]] - d.p0;
  d.e2 = data.positions[t.v[2]] - d.p0;
  Vec3 c = cross(d.e1, d.e2);
  float len = length(c);
  d.area = 0.5f * len;
  d.ng = len > 0 ? c / len : Vec3(0, 0, 1);
  d.material = t.material;
  d.v[0] = t.v[0];
  d.v[1] = t.v[1];
  d.v[2] = t.v[2];
  // Vertex normals that all equal the face normal interpolate to it: shade such
  // triangles (the walls of most scenes) as flat and skip the interpolation.
  d.has_normals = t.has_normals && !(len > 0 && data.normals[t.v[0]] == d.ng &&
                                     data.normals[t.v[1]] == d.ng && data.normals[t.v[2]] == d.ng);
  d.has_uvs = t.has_uvs;
  d.has_colors = t.has_colors & !data.colors.empty();
  return d;
}

/// Attaches the triangles (with the scene's vertex positions) to Embree scene `scene` as one
/// committed triangle geometry.
void attach_triangles(RTCDevice dev, RTCScene scene, const std::vector<Vec3>& positions,
                      const std::vector<TriangleData>& tris) {
  RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), positions.size()));
  for (size_t i = 0; i < positions.size(); ++i) {
    vb[3 * i] = positions[i].x;
    vb[3 * i + 1] = positions[i].y;
    vb[3 * i + 2] = positions[i].z;
  }
  auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), tris.size()));
  for (size_t i = 0; i < tris.size(); ++i)
    for (int k = 0; k < 3; ++k) ib[3 * i + k] = tris[i].v[k];
  rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
}

/// Vertex attribute c (0..2) of four lanes' triangles (vertex indices v[j]), zero for lanes
/// outside `lanes`.
simd::V3 lane_attribute3(const std::vector<Vec3>& a, const uint32_t* const v[4], uint32_t lanes,
                         int c) {
  static const Vec3 kZero3{};
  const Vec3* p[4];
  for (size_t j = 0; j < 4; ++j) p[j] = lanes >> j & 1u ? &a[v[j][c]] : &kZero3;
  return simd::gather(*p[0], *p[1], *p[2], *p[3]);
}

/// Coordinate x or y of vertex attribute c (0..2) of four lanes' triangles, zero for lanes
/// outside `lanes`.
simd::F4 lane_attribute2(const std::vector<Vec2>& a, const uint32_t* const v[4], uint32_t lanes,
                         int c, bool y) {
  static const Vec2 kZero2{};
  const Vec2* p[4];
  for (size_t j = 0; j < 4; ++j) p[j] = lanes >> j & 1u ? &a[v[j][c]] : &kZero2;
  return y ? simd::F4{p[0]->y, p[1]->y, p[2]->y, p[3]->y}
           : simd::F4{p[0]->x, p[1]->x, p[2]->x, p[3]->x};
}

/// Four lanes' shading normals: the interpolated vertex normals of the lanes in `normals`
/// (unit, on g's side) where they have a finite positive length, else the geometric normal g.
simd::V3 lane_shading_normals(const std::vector<Vec3>& a, const uint32_t* const v[4],
                              uint32_t normals, simd::F4 b0, simd::F4 b1, simd::F4 b2, simd::V3 g) {
  using namespace simd;
  const V3 nn = lane_attribute3(a, v, normals, 0) * b0 + lane_attribute3(a, v, normals, 1) * b1 +
                lane_attribute3(a, v, normals, 2) * b2;
  const F4 len = sqrt(dot(nn, nn));
  const V3 unit = div(nn, len);
  const I4 use = mask_of(normals) & (len > 0) & is_finite(len);
  return select(use, select(dot(unit, g) < 0, neg(unit), unit), g);
}

/// Stores four lanes' texture coordinates at u and v (the lanes in `keep`): interpolated for
/// the lanes in `uvs`, zero for the others.
void store_lane_uvs(float* u, float* v, const std::vector<Vec2>& a, const uint32_t* const vi[4],
                    uint32_t uvs, simd::F4 b0, simd::F4 b1, simd::F4 b2, simd::I4 keep) {
  using namespace simd;
  if (uvs == 0) {
    store(u, splat(0.0f), keep);
    store(v, splat(0.0f), keep);
    return;
  }
  const I4 with = mask_of(uvs);
  for (bool y : {false, true}) {
    const F4 t = lane_attribute2(a, vi, uvs, 0, y) * b0 + lane_attribute2(a, vi, uvs, 1, y) * b1 +
                 lane_attribute2(a, vi, uvs, 2, y) * b2;
    store(y ? v : u, with ? t : splat(0.0f), keep);
  }
}

}  // namespace

RTCDevice Scene::device() {
  static RTCDevice dev = [] {
    RTCDevice d = rtcNewDevice(nullptr);
    if (!d) throw std::runtime_error("embree: cannot create a device");
    rtcSetDeviceErrorFunction(d, embree_error, nullptr);
    return d;
  }();
  return dev;
}

Traversal parse_traversal(std::string_view name) {
  if (name == "robust") return Traversal::Robust;
  if (name == "fast") return Traversal::Fast;
  throw std::invalid_argument("unknown traversal '" + std::string(name) +
                              "' (expected robust or fast)");
}

std::string_view traversal_name(Traversal t) { return t == Traversal::Fast ? "fast" : "robust"; }

Scene::Scene(SceneData data, Traversal traversal) : data_(std::move(data)) {
  tris_.reserve(data_.triangles.size());
  hit_tris_.reserve(data_.triangles.size());
  for (const Triangle& t : data_.triangles) {
    const TriangleData d = triangle_data(data_, t);
    tris_.push_back(d);
    HitTriangle& h = hit_tris_.emplace_back();
    h.p0 = d.p0;
    h.p1 = data_.positions[t.v[1]];
    h.p2 = data_.positions[t.v[2]];
    h.ng = d.ng;
    for (int k = 0; k < 3; ++k) h.v[k] = t.v[k];
    if (t.material & (HitTriangle::kHasNormals | HitTriangle::kHasUvs))
      throw std::invalid_argument("scene: material index " + std::to_string(t.material) +
                                  " out of range");
    h.material_flags = t.material | (d.has_normals ? HitTriangle::kHasNormals : 0u) |
                       (d.has_uvs ? HitTriangle::kHasUvs : 0u);
    for (uint32_t v : t.v) bounds_.expand(data_.positions[v]);
  }
  for (const PunctualLight& l : data_.lights) bounds_.expand(l.position);
  for (const Material& m : data_.materials) shading_.push_back(shading_of(m));
  for (const Material& m : data_.materials) normal_maps_ |= m.normal_texture >= 0;

  RTCDevice dev = device();
  rtc_scene_ = rtcNewScene(dev);
  rtcSetSceneFlags(rtc_scene_,
                   traversal == Traversal::Robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(rtc_scene_, RTC_BUILD_QUALITY_HIGH);
  if (!tris_.empty()) attach_triangles(dev, rtc_scene_, data_.positions, tris_);
  rtcCommitScene(rtc_scene_);
  lights_ = std::make_unique<LightSet>(data_, tris_, bounds_);
}

Scene::~Scene() {
  if (rtc_scene_) rtcReleaseScene(rtc_scene_);
}

void fill_ray(RTCRay& r, const Ray& ray) {
  r.org_x = ray.o.x;
  r.org_y = ray.o.y;
  r.org_z = ray.o.z;
  r.dir_x = ray.d.x;
  r.dir_y = ray.d.y;
  r.dir_z = ray.d.z;
  r.tnear = 0;
  r.tfar = ray.tmax;
  r.mask = ~0u;
  r.flags = 0;
  r.time = 0;
}

void fill_ray8(RTCRay8& packet, int valid[8], std::span<const Ray> rays) {
  for (size_t k = 0; k < 8; ++k) {
    valid[k] = k < rays.size() ? -1 : 0;
    const Ray& ray = rays[k < rays.size() ? k : 0];
    packet.org_x[k] = ray.o.x;
    packet.org_y[k] = ray.o.y;
    packet.org_z[k] = ray.o.z;
    packet.dir_x[k] = ray.d.x;
    packet.dir_y[k] = ray.d.y;
    packet.dir_z[k] = ray.d.z;
    packet.tnear[k] = 0;
    packet.tfar[k] = ray.tmax;
    packet.mask[k] = ~0u;
    packet.flags[k] = 0;
    packet.time[k] = 0;
  }
}

std::optional<SurfaceHit> Scene::intersect(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  fill_ray(rh.ray, ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_scene_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  std::optional<SurfaceHit> h(std::in_place);
  fill_hit(*h, rh.hit.primID, rh.hit.u, rh.hit.v, rh.ray.tfar);
  return h;
}

void Scene::intersect_packet(std::span<const Ray> rays, std::span<std::optional<SurfaceHit>> hits,
                             bool coherent) const {
  if (rays.size() > kPacketSize || hits.size() < rays.size())
    throw std::invalid_argument("Scene::intersect_packet: at most 8 rays, and a hit slot for each");
  if (rays.empty()) return;
  alignas(32) int valid[kPacketSize];
  RTCRayHit8 rh;  // RTC_ALIGN(32) in Embree's header
  fill_ray8(rh.ray, valid, rays);
  trace_lanes(rh, (1u << rays.size()) - 1, coherent);
  for (size_t k = 0; k < rays.size(); ++k) {
    if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID)
      hits[k].reset();
    else
      fill_hit(hits[k].emplace(), rh.hit.primID[k], rh.hit.u[k], rh.hit.v[k], rh.ray.tfar[k]);
  }
}

void Scene::fill_hit(SurfaceHit& h, uint32_t prim, float b1, float b2, float t_hit) const {
  const TriangleData& t = tris_[prim];
  const float b0 = 1 - b1 - b2;
  const Vec3 p0 = t.p0, p1 = data_.positions[t.v[1]], p2 = data_.positions[t.v[2]];
  h.p = p0 * b0 + p1 * b1 + p2 * b2;
  // pbrt's bound, made isotropic: per-axis bounds vanish on axis-aligned planes through
  // zero, where a ray starting exactly on the plane would hit it again at t = 0.
  h.p_error = Vec3(max_component(vabs(p0 * b0) + vabs(p1 * b1) + vabs(p2 * b2)) * gamma_bound(7));
  h.ng = t.ng;
  h.t = t_hit;
  h.prim = prim;
  h.bary = {b1, b2};
  h.material = t.material;
  h.ns = t.ng;
  if (t.has_normals) {
    Vec3 n = data_.normals[t.v[0]] * b0 + data_.normals[t.v[1]] * b1 + data_.normals[t.v[2]] * b2;
    float len = length(n);
    if (len > 0 && std::isfinite(len)) {
      n = n / len;
      h.ns = dot(n, t.ng) < 0 ? -n : n;
    }
  }
  if (t.has_uvs) {
    Vec2 a = data_.uvs[t.v[0]], b = data_.uvs[t.v[1]], c = data_.uvs[t.v[2]];
    h.uv = {a.x * b0 + b.x * b1 + c.x * b2, a.y * b0 + b.y * b1 + c.y * b2};
    if (normal_maps_ && shading_[t.material].normal_texture >= 0) h.ns = normal_mapped(h);
  } else {
    h.uv = {};
  }
}

void Scene::normal_map_lanes(uint32_t mask, HitLanes& h, size_t first) const {
  for (size_t k = 0; k < Scene::kPacketSize; ++k) {
    const size_t lane = first + k;
    if (!(mask >> k & 1u) || !(h.valid >> lane & 1u)) continue;
    if (shading_[h.material[lane]].normal_texture < 0 || !tris_[h.prim[lane]].has_uvs) continue;
    const Vec3 ns = normal_mapped(h.get(lane));
    h.nsx[lane] = ns.x, h.nsy[lane] = ns.y, h.nsz[lane] = ns.z;
  }
}

Vec3 Scene::normal_mapped(const SurfaceHit& h) const {
  const Material& m = data_.materials[h.material];
  const TriangleData& t = tris_[h.prim];
  const Vec2 uv0 = m.normal_uv.point(data_.uvs[t.v[0]]), uv1 = m.normal_uv.point(data_.uvs[t.v[1]]),
             uv2 = m.normal_uv.point(data_.uvs[t.v[2]]);
  const Vec2 d1{uv1.x - uv0.x, uv1.y - uv0.y}, d2{uv2.x - uv0.x, uv2.y - uv0.y};
  const float det = d1.x * d2.y - d1.y * d2.x;
  if (!(std::fabs(det) > 1e-20f)) return h.ns;
  const Vec3 dpdu = (t.e1 * d2.y - t.e2 * d1.y) / det, dpdv = (t.e2 * d1.x - t.e1 * d2.x) / det;
  const Vec3 n = h.ns;
  Vec3 tangent = dpdu - n * dot(n, dpdu);
  if (!(length(tangent) > 0)) return h.ns;
  tangent = normalize(tangent);
  Vec3 up = -dpdv - n * dot(n, -dpdv) - tangent * dot(tangent, -dpdv);  // glTF: G points to -v
  up = length(up) > 0 ? normalize(up) : cross(n, tangent);
  const Color c = data_.textures[size_t(m.normal_texture)].lookup(m.normal_uv.point(h.uv));
  const Vec3 local{(2 * c.x - 1) * m.normal_scale, (2 * c.y - 1) * m.normal_scale, 2 * c.z - 1};
  const Vec3 ns = tangent * local.x + up * local.y + n * local.z;
  const float len = length(ns);
  if (!(len > 0) || !std::isfinite(len) || dot(ns, h.ng) <= 0) return h.ns;
  return ns / len;
}

void Scene::fill_hits(const RTCRayHit8& rh, uint32_t mask, HitLanes& h, size_t first) const {
  using namespace simd;
  // The arithmetic of fill_hit, in the same order, four lanes at a time: the per-triangle
  // data are gathered lane by lane (zeros for lanes without a hit), the rest is vector code.
  for (size_t o = 0; o < kPacketSize; o += 4) {
    const uint32_t m = mask >> o & 0xfu;
    if (m == 0) continue;
    // Each lane's triangle record (a zero record for lanes without a hit), read straight
    // into vectors, so that no vector is loaded from narrower stores just made.
    static const HitTriangle kNone{};
    const HitTriangle* tri[4];
    uint32_t hit = 0, normals = 0, uvs = 0;
    for (size_t j = 0; j < 4; ++j) {
      const size_t k = o + j;
      tri[j] = &kNone;
      if (!(m >> j & 1u) || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
      const uint32_t prim = rh.hit.primID[k];
      const HitTriangle& t = hit_tris_[prim];
      tri[j] = &t;
      hit |= 1u << j;
      if (t.material_flags & HitTriangle::kHasNormals) normals |= 1u << j;
      if (t.material_flags & HitTriangle::kHasUvs) uvs |= 1u << j;
      h.prim[first + k] = prim;
      h.material[first + k] = t.material();
      h.b1[first + k] = rh.hit.u[k];
      h.b2[first + k] = rh.hit.v[k];
      h.t[first + k] = rh.ray.tfar[k];
    }
    auto field = [&](Vec3 HitTriangle::*f) {
      return gather(tri[0]->*f, tri[1]->*f, tri[2]->*f, tri[3]->*f);
    };
    // Each lane's vertex indices, for the vertex attributes.
    const uint32_t* const vertices[4] = {tri[0]->v, tri[1]->v, tri[2]->v, tri[3]->v};
    const I4 keep = mask_of(hit);
    h.valid = (h.valid & ~(m << (first + o))) | (hit << (first + o));
    if (hit == 0) continue;
    const F4 b1 = load(rh.hit.u + o), b2 = load(rh.hit.v + o);
    const F4 b0 = 1.0f - b1 - b2;
    const V3 q0 = field(&HitTriangle::p0) * b0, q1 = field(&HitTriangle::p1) * b1,
             q2 = field(&HitTriangle::p2) * b2;
    store(h.px + first + o, h.py + first + o, h.pz + first + o, q0 + q1 + q2, keep);
    store(h.err + first + o, max_component(abs(q0) + abs(q1) + abs(q2)) * gamma_bound(7), keep);
    const V3 g = field(&HitTriangle::ng);
    store(h.ngx + first + o, h.ngy + first + o, h.ngz + first + o, g, keep);
    const V3 ns =
        normals != 0 ? lane_shading_normals(data_.normals, vertices, normals, b0, b1, b2, g) : g;
    store(h.nsx + first + o, h.nsy + first + o, h.nsz + first + o, ns, keep);
    store_lane_uvs(h.u + first + o, h.v + first + o, data_.uvs, vertices, uvs, b0, b1, b2, keep);
  }
  if (normal_maps_) normal_map_lanes(mask, h, first);
}

void Scene::trace_lanes(RTCRayHit8& rh, uint32_t mask, bool coherent) const {
  for (size_t k = 0; k < kPacketSize; ++k) {
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  if ((mask & (mask - 1)) == 0 || single_ray_lanes_) {  // one ray: as intersect() traces it
    for (uint32_t b = mask; b != 0; b &= b - 1) {
      const int k = std::countr_zero(b);
      RTCRayHit r;
      r.ray = {rh.ray.org_x[k], rh.ray.org_y[k], rh.ray.org_z[k], rh.ray.tnear[k],
               rh.ray.dir_x[k], rh.ray.dir_y[k], rh.ray.dir_z[k], rh.ray.time[k],
               rh.ray.tfar[k],  rh.ray.mask[k],  rh.ray.id[k],    rh.ray.flags[k]};
      r.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      r.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(rtc_scene_, &ctx, &r);
      rh.ray.tfar[k] = r.ray.tfar;
      rh.hit.u[k] = r.hit.u;
      rh.hit.v[k] = r.hit.v;
      rh.hit.primID[k] = r.hit.primID;
      rh.hit.geomID[k] = r.hit.geomID;
    }
    return;
  }
  ctx.flags =
      coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  alignas(32) int valid[kPacketSize];
  for (size_t k = 0; k < kPacketSize; ++k) valid[k] = mask >> k & 1u ? -1 : 0;
  rtcIntersect8(valid, rtc_scene_, &ctx, &rh);
}

void Scene::intersect_lanes(RTCRayHit8& rh, uint32_t mask, HitLanes& hits, bool coherent,
                            size_t first) const {
  mask &= (1u << kPacketSize) - 1;
  if (mask == 0) return;
  trace_lanes(rh, mask, coherent);
  fill_hits(rh, mask, hits, first);
}

uint32_t Scene::occluded_lanes(RTCRay8& r, uint32_t mask) const {
  mask &= (1u << kPacketSize) - 1;
  if (mask == 0) return 0;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  if ((mask & (mask - 1)) == 0 || single_ray_lanes_) {  // one ray: as occluded() traces it
    uint32_t blocked = 0;
    for (uint32_t b = mask; b != 0; b &= b - 1) {
      const int k = std::countr_zero(b);
      RTCRay one{r.org_x[k], r.org_y[k], r.org_z[k], r.tnear[k], r.dir_x[k], r.dir_y[k],
                 r.dir_z[k], r.time[k],  r.tfar[k],  r.mask[k],  r.id[k],    r.flags[k]};
      rtcOccluded1(rtc_scene_, &ctx, &one);
      if (one.tfar < 0) blocked |= 1u << k;
    }
    return blocked;
  }
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  alignas(32) int valid[kPacketSize];
  for (size_t k = 0; k < kPacketSize; ++k) valid[k] = mask >> k & 1u ? -1 : 0;
  rtcOccluded8(valid, rtc_scene_, &ctx, &r);
  uint32_t blocked = 0;
  for (size_t k = 0; k < kPacketSize; ++k)
    if ((mask >> k & 1u) && r.tfar[k] < 0) blocked |= 1u << k;  // Embree sets tfar to -inf on a hit
  return blocked;
}

SurfaceHit HitLanes::get(size_t k) const {
  SurfaceHit h;
  h.p = {px[k], py[k], pz[k]};
  h.p_error = Vec3(err[k]);
  h.ng = {ngx[k], ngy[k], ngz[k]};
  h.ns = {nsx[k], nsy[k], nsz[k]};
  h.uv = {u[k], v[k]};
  h.bary = {b1[k], b2[k]};
  h.t = t[k];
  h.prim = prim[k];
  h.material = material[k];
  return h;
}

void HitLanes::set(size_t k, const SurfaceHit& h) {
  px[k] = h.p.x, py[k] = h.p.y, pz[k] = h.p.z;
  err[k] = h.p_error.x;
  ngx[k] = h.ng.x, ngy[k] = h.ng.y, ngz[k] = h.ng.z;
  nsx[k] = h.ns.x, nsy[k] = h.ns.y, nsz[k] = h.ns.z;
  u[k] = h.uv.x, v[k] = h.uv.y;
  b1[k] = h.bary.x, b2[k] = h.bary.y;
  t[k] = h.t;
  prim[k] = h.prim;
  material[k] = h.material;
  valid |= 1u << k;
}

bool Scene::occluded(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  fill_ray(r, ray);
  rtcOccluded1(rtc_scene_, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar to -inf on a hit
}

Bsdf Scene::bsdf(const SurfaceHit& hit) const {
  if (!textured(hit.material, hit.prim)) return shading_[hit.material].bsdf;
  const Material& m = data_.materials[hit.material];
  const TriangleData& t = tris_[hit.prim];
  std::pair<Vec2, Vec2> footprint;
  if (footprint_ && t.has_uvs) footprint = uv_footprint(hit);
  // One texture's value at the hit, through its KHR_texture_transform.
  auto sample = [&](int index, const UvTransform& uv) {
    const Texture& texture = data_.textures[size_t(index)];
    const Vec2 at = uv.point(hit.uv);
    if (!footprint_ || !texture.filtered()) return texture.lookup(at);
    return texture.lookup(at, uv.vector(footprint.first), uv.vector(footprint.second));
  };
  Color base(1.0f);
  if (m.base_color_texture >= 0 && t.has_uvs) base = sample(m.base_color_texture, m.base_color_uv);
  if (t.has_colors) {
    const float b1 = hit.bary.x, b2 = hit.bary.y;
    base = base * (data_.colors[t.v[0]] * (1 - b1 - b2) + data_.colors[t.v[1]] * b1 +
                   data_.colors[t.v[2]] * b2);
  }
  if (m.metallic_roughness_texture < 0 || !t.has_uvs) return Bsdf::from_material(m, base);
  Material varied = m;  // G scales the roughness, B the metallic factor
  const Color mr = sample(m.metallic_roughness_texture, m.metallic_roughness_uv);
  varied.metallic = m.metallic * mr.z;
  varied.roughness = m.roughness * mr.y;
  Bsdf b = Bsdf::from_material(varied, base);
  return b;
}

void Scene::filter_textures(const Camera& camera, int height, uint64_t spp) {
  if (height < 1 || spp < 1)
    throw std::invalid_argument("filter_textures: height and spp must be positive");
  // A pixel at unit distance is 2 tan(yfov / 2) / height wide (square pixels).
  const float pixel = 2 * std::tan(camera.yfov / 2) / float(height);
  const float scale = pixel * std::max(0.125f, 1 / std::sqrt(float(spp)));
  footprint_ = Footprint{camera.position, camera.right * scale, camera.up * scale};
  for (Texture& t : data_.textures) t.make_filtered();
}

std::pair<Vec2, Vec2> Scene::uv_footprint(const SurfaceHit& hit) const {
  const TriangleData& t = tris_[hit.prim];
  if (!footprint_ || !t.has_uvs) return {};
  // The pixel's two axes at the hit's distance, carried along the view ray onto the surface.
  Vec3 d = hit.p - footprint_->eye;
  const float dist = length(d);
  if (!(dist > 0)) return {};
  d = d / dist;
  float dn = dot(d, t.ng);
  if (std::fabs(dn) < 1e-3f) dn = std::copysign(1e-3f, dn);  // grazing: OIIO caps the anisotropy
  auto onto_surface = [&](Vec3 o) { return o - d * (dot(o, t.ng) / dn); };
  const Vec3 dpdx = onto_surface(footprint_->right * dist),
             dpdy = onto_surface(footprint_->up * dist);
  // Surface offsets to texture offsets: barycentric changes (least squares on the edges), then
  // the triangle's TEXCOORD_0 edges.
  const float a = dot(t.e1, t.e1), b = dot(t.e1, t.e2), c = dot(t.e2, t.e2), det = a * c - b * b;
  if (!(std::fabs(det) > 0)) return {};
  const Vec2 uv0 = data_.uvs[t.v[0]], uv1 = data_.uvs[t.v[1]], uv2 = data_.uvs[t.v[2]];
  const Vec2 du1{uv1.x - uv0.x, uv1.y - uv0.y}, du2{uv2.x - uv0.x, uv2.y - uv0.y};
  auto to_uv = [&](Vec3 o) {
    const float p = dot(o, t.e1), q = dot(o, t.e2);
    const float b1 = (c * p - b * q) / det, b2 = (a * q - b * p) / det;
    return Vec2{b1 * du1.x + b2 * du2.x, b1 * du1.y + b2 * du2.y};
  };
  return {to_uv(dpdx), to_uv(dpdy)};
}

}  // namespace caustic
