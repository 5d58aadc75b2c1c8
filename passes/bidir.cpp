// The bidirectional strategies of passes/bidir.h. Notation of docs/bidirectional.md: a
// subpath's partial quantities after it arrives at a vertex are d_vcm = term(1 / p_fwd(v))
// (the density of the vertex from its predecessor, area measure), d_vc the sum of the terms of
// the connection strategies further back along the subpath, d_vm those of the merges, with
// term(r) = r^2 (power heuristic) and the reverse densities that only a connection can tell
// multiplied in at connection time.
#include "passes/bidir.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "core/mis.h"
#include "core/warp.h"
#include "passes/final_gather.h"
#include "passes/shading.h"
#include "passes/vertex_grid.h"

namespace caustic {

namespace {

double term(double ratio) { return power_heuristic_ratio(ratio); }

/// 1 / (1 + the other strategies' terms); 0 when they overflowed (or came out NaN).
float weight_of(double others) {
  return std::isfinite(others) && others >= 0 ? static_cast<float>(1 / (1 + others)) : 0.0f;
}

/// Geometric cosines are kept away from 0: a vertex hit exactly edge-on has an area density of
/// 0, and its terms become large, not infinite.
constexpr float kMinCos = 1e-7f;

/// The subpath arrives at a vertex `dist` away whose geometric normal makes cosine `cos_in`
/// with the segment. `finite`: false for the first segment from the environment or a
/// directional light, whose origin densities are already per unit of projected area.
void arrive(SubpathMis& m, float dist, float cos_in, bool finite) {
  if (finite) m.vcm *= term(static_cast<double>(dist) * dist);
  const double c = term(static_cast<double>(std::max(cos_in, kMinCos)));
  m.vcm /= c;
  m.vc /= c;
  m.vm /= c;
}

/// The subpath leaves a vertex by a BSDF sample of density pdf_fwd whose reverse density (the
/// vertex sampling its predecessor from the new direction) is pdf_rev, cos_out the geometric
/// cosine of the new direction. At an ideal specular vertex no strategy can connect or merge:
/// d_vcm is 0 and the discrete probabilities cancel.
void leave(SubpathMis& m, const BidirSetup& b, float pdf_fwd, float pdf_rev, float cos_out,
           bool delta) {
  const double c = std::max(cos_out, kMinCos);
  if (delta) {
    m.vcm = 0;
    m.vc *= term(c);
    m.vm *= term(c);
    return;
  }
  const double g = term(c / pdf_fwd), rev = term(static_cast<double>(pdf_rev));
  const double vc = g * (m.vc * rev + m.vcm + b.vm_factor);
  const double vm = g * (m.vm * rev + m.vcm * b.vc_factor + 1);
  m.vcm = term(1.0 / pdf_fwd);
  m.vc = vc;
  m.vm = vm;
}

/// Two ways a light subpath can begin at an emitter point: next-event estimation picks it
/// with density `direct` (per square metre for area lights, per steradian for the
/// environment, the choice's probability for delta lights) and emission picks it and the
/// direction it leaves in with density `emission` (sample_le's pdf_pos x pdf_dir).
struct EmitterDensity {
  double direct = 0, emission = 0;
};

/// The densities of the point next-event estimation sampled on light `l` (chosen with
/// probability pmf), seen from the vertex along ls.wi.
EmitterDensity nee_density(const LightSet& lights, const Light& l, float pmf,
                           const LightSample& ls) {
  const double disc = kPi * sqr(lights.emission_radius());
  switch (l.kind) {
    case LightKind::Area: {  // the choice's probability as emission and s = 0 read it
      const double direct = lights.pdf_area_point(l.triangle);
      return {direct, direct * std::max(-dot(l.ng, ls.wi), 0.0f) * kInvPi};
    }
    case LightKind::Point:
      return {pmf, pmf * warp::uniform_sphere_pdf({})};
    case LightKind::Spot: {
      const Vec3 local = Frame(l.direction).to_local(-ls.wi);
      return {pmf, pmf * warp::uniform_cone_pdf(local, l.cos_outer)};
    }
    case LightKind::Directional:
      return {pmf, pmf / disc};
    case LightKind::Environment:
      return {ls.pdf, pmf / disc * warp::uniform_sphere_pdf({})};
  }
  return {};
}

/// A camera subpath's vertex, as its strategies read it.
struct CameraVertex {
  const SurfaceHit& hit;
  const Shading& sh;
  Vec3 wo;
  Vec3 wo_local;
  Color beta;
  const SubpathMis& mis;
  int depth;  // bounces before it (0: the camera ray's hit); t = depth + 2
};

/// The BSDF of a vertex toward wi (f |cos| and the two densities), when wi is on a side the
/// BSDF can send light to; nullopt otherwise.
struct Toward {
  Color f;
  float pdf_fwd, pdf_rev;  // sampling wi from wo, and wo from wi
  Vec3 wi_local;
};
std::optional<Toward> toward(const Shading& sh, Vec3 wo, Vec3 wo_local, Vec3 wi) {
  const bool transmission = dot(wi, sh.ng) * dot(wo, sh.ng) < 0;
  if (transmission && !sh.bsdf.has_transmission()) return std::nullopt;
  const Vec3 wi_local = sh.frame.to_local(wi);
  const Color f = sh.bsdf.eval(wo_local, wi_local);
  if (is_black(f)) return std::nullopt;
  return Toward{f, sh.bsdf.pdf(wo_local, wi_local), sh.bsdf.pdf(wi_local, wo_local), wi_local};
}

/// s = 1: next-event estimation at a camera vertex (its numbers at bounce dimension `dim`).
Color next_event(const BidirSetup& b, const CameraVertex& z, Sampler& sampler, uint32_t dim,
                 RayCounts& rays, StrategySink* sink, uint32_t pixel) {
  const LightSet& lights = b.scene.lights();
  sampler.seek(dim + dims::kLightPoint);
  const Vec2 u = sampler.next_2d();
  const auto chosen = lights.choose(u);
  if (!chosen) return {};
  const auto ls = lights.sample_li(z.hit.p, u);
  if (!ls || is_black(ls->li) || !(ls->pdf > 0)) return {};
  const auto t = toward(z.sh, z.wo, z.wo_local, ls->wi);
  if (!t) return {};
  const Light& light = lights.lights()[chosen->pick.index];
  const EmitterDensity e = nee_density(lights, light, chosen->pick.pmf, *ls);
  const bool finite = !std::isinf(ls->dist);
  const double d2 = finite ? static_cast<double>(ls->dist) * ls->dist : 1.0;
  const float cos_z = std::fabs(dot(ls->wi, z.sh.ng));
  // Light side: the camera path continuing and hitting the light (s = 0), by the BSDF's
  // density against the light sample's, both per steradian; none for a delta light.
  const double w_light = ls->delta ? 0.0 : term(t->pdf_fwd / ls->pdf);
  // Camera side: the light path emitted there reaching this vertex (s = 2), and beyond.
  const double w_camera = term(e.emission * cos_z / (d2 * e.direct)) *
                          (b.vm_factor + z.mis.vcm + z.mis.vc * term(t->pdf_rev));
  const Color c = z.beta * t->f * ls->li / ls->pdf;
  const float w = weight_of(w_light + w_camera);
  if (is_black(c)) return {};
  const Ray shadow = std::isinf(ls->dist)
                         ? Scene::spawn(z.hit, ls->wi)
                         : Scene::spawn_to(z.hit, ls->p_light, ls->n_light, ls->p_light_error);
  ++rays.shadow;
  if (b.scene.occluded(shadow)) return {};
  if (sink) sink->add(1, z.depth + 2, pixel, c, w);
  return c * w;
}

/// The shadow ray of a connection: from z's hit to the light vertex, both ends moved off their
/// surfaces by their error bounds (Scene::spawn_to), stopping 1e-6 of its length short of the
/// moved end, not spawn_to's 1e-4. The end is off its surface already; what the margin must not
/// miss is another surface that close to the vertex: a light vertex 2e-5 m from the inside
/// corner of a closed box, joined to a point outside, crosses the near wall within the last
/// 1e-4 of a 1 m segment (light leaked out of a sealed box that way).
Ray connection_ray(const SurfaceHit& z, const LightVertex& y) {
  const Vec3 o = offset_ray_origin(z.p, z.p_error, z.ng, y.p - z.p);
  const Vec3 t = offset_ray_origin(y.p, Vec3(y.p_error), y.ng, o - y.p);
  const Vec3 d = t - o;
  const float len = length(d);
  if (!(len > 0)) return {o, z.ng, 0};
  return {o, d / len, len * (1 - 1e-6f)};
}

/// s >= 2, t >= 2: a camera vertex joined to a light vertex by one shadow ray.
/// `scale`: how many connections this one stands for (connect_light_path).
Color connect(const BidirSetup& b, const CameraVertex& z, const LightVertex& y, RayCounts& rays,
              StrategySink* sink, uint32_t pixel, float scale) {
  Vec3 d = y.p - z.hit.p;
  const float dist2 = dot(d, d);
  if (!(dist2 > 0)) return {};
  // A light vertex on the camera vertex's own plane (or the reverse) within their rounding
  // errors: the true cosine is 0, so is the contribution, and the shadow ray would run along
  // the surface, where it can slip past the edge of a wall standing on it (the two faces of a
  // zero-thickness wall are one plane: light inside a sealed box leaked out this way).
  const float err = dot(vabs(z.sh.ng), z.hit.p_error) + y.p_error;
  if (std::fabs(dot(d, z.sh.ng)) <= 4 * err || std::fabs(dot(d, y.ng)) <= 4 * err) return {};
  const float dist = std::sqrt(dist2);
  d = d / dist;
  const auto tz = toward(z.sh, z.wo, z.wo_local, d);
  if (!tz) return {};
  const Shading ys{Frame(y.ns), y.ng, y.bsdf};
  const auto ty = toward(ys, y.wo, ys.frame.to_local(y.wo), -d);
  if (!ty) return {};
  const float cos_y = std::fabs(dot(d, y.ng)), cos_z = std::fabs(dot(d, z.sh.ng));
  // Each side's density of the other side's vertex, per square metre.
  const double camera_picks_y = static_cast<double>(tz->pdf_fwd) * cos_y / dist2;
  const double light_picks_z = static_cast<double>(ty->pdf_fwd) * cos_z / dist2;
  const double w_light =
      term(camera_picks_y) * (b.vm_factor + y.mis.vcm + y.mis.vc * term(ty->pdf_rev));
  const double w_camera =
      term(light_picks_z) * (b.vm_factor + z.mis.vcm + z.mis.vc * term(tz->pdf_rev));
  // The light vertex scatters importance: the adjoint shading-normal correction (as the light
  // tracer's camera connections); its geometric cosine toward z is in that correction.
  const Color fy = ty->f * shading_correction(y.wo, -d, y.ng, y.ns);
  const Color c = z.beta * tz->f * fy * y.beta * (scale / dist2);
  if (is_black(c)) return {};
  ++rays.shadow;
  if (b.scene.occluded(connection_ray(z.hit, y))) return {};
  const float w = weight_of(w_light + w_camera);
  if (sink) sink->add(y.depth + 1, z.depth + 2, pixel, c, w);
  return c * w;
}

/// Vertex merging at a camera vertex: every light vertex of the iteration within the radius
/// (its path length allowed, on the side of the surface the BSDF sends light to) and visible
/// from it (photon_visible, as photon mapping's estimates: a wall thinner than the radius would
/// let light through) as a photon, density-estimated over the disc of the radius. Each merge
/// costs a visibility ray, so as connect_light_path does, a camera vertex that finds more than
/// kMaxMerges vertices within the radius merges a systematic sample of kMaxMerges of them
/// (offset from the bounce's kLightChoice number, which next-event estimation leaves unread),
/// each counted n / kMaxMerges times: the same expectation, and a bounded cost where light
/// vertices crowd (18 per query in a closed room of albedo 0.999 at 16 x 16 pixels). The
/// candidates are picked before they are read (LightVertexGrid::query_indices).
Color merge(const BidirSetup& b, const CameraVertex& z, Sampler& sampler, uint32_t dim,
            RayCounts& rays) {
  thread_local std::vector<uint32_t> found;  // candidates: indices of the vertices within r
  found.clear();
  b.grid->query_indices(z.hit.p, [&](uint32_t i, float) { found.push_back(i); });
  const size_t n = found.size();
  size_t take = n;
  double u = 0, stride = 1;
  if (n > static_cast<size_t>(kMaxMerges)) {
    take = kMaxMerges;
    sampler.seek(dim + dims::kLightChoice);
    u = sampler.next_1d();
    stride = static_cast<double>(n) / kMaxMerges;
  }
  const std::span<const LightVertex> vertices = b.grid->vertices();
  Color sum;
  for (size_t k = 0; k < take; ++k) {
    const size_t i = take == n ? k : std::min(n - 1, static_cast<size_t>((k + u) * stride));
    const LightVertex& y = vertices[found[i]];
    if (y.depth + z.depth > b.max_depth) continue;
    const auto t = toward(z.sh, z.wo, z.wo_local, y.wo);
    if (!t || !photon_visible(b.scene, z.hit, z.sh.ng, y.p, y.ng, rays)) continue;
    // The light path's flux arrives through its geometric cosine; the camera vertex's BSDF
    // reads the shading cosine (eval's |cos|): f |cos_s| / |cos_g|.
    const float cos_g = std::max(std::fabs(dot(y.wo, z.sh.ng)), 1e-6f);
    float w = 1;
    if (!b.merge_first) {
      const double w_light = y.mis.vcm * b.vc_factor + y.mis.vm * term(t->pdf_fwd);
      const double w_camera = z.mis.vcm * b.vc_factor + z.mis.vm * term(t->pdf_rev);
      w = weight_of(w_light + w_camera);
    }
    sum += t->f * y.beta * (w / cos_g);
  }
  return z.beta * sum * static_cast<float>(b.merge_scale * stride);
}

/// The connections of a camera vertex to the light path's vertices that the depth allows (n of
/// them, in order of depth): all of them when n <= kMaxConnections, else a systematic sample of
/// kMaxConnections (offset u, stride n / kMaxConnections: each vertex is taken with probability
/// exactly kMaxConnections / n) whose contributions count n / kMaxConnections times. Unbiased,
/// since a strategy's chance of being taken does not depend on the path it makes (only on how
/// long its light path went on); the MIS weights are those of the full set, which still sum
/// to one over the strategies of a path. It bounds a sample's cost by the camera path's length
/// times kMaxConnections where every-to-every would grow as the product of the two lengths
/// (1 / (1 - a)^2 connections in a closed room of albedo a: 10^6 at a = 0.999).
Color connect_light_path(const BidirSetup& b, const CameraVertex& z, Sampler& sampler, uint32_t dim,
                         std::span<const LightVertex> light_path, RayCounts& rays,
                         StrategySink* sink, uint32_t pixel) {
  // The light path is in order of depth: the vertices the depth allows are a prefix.
  const size_t n =
      static_cast<size_t>(std::partition_point(light_path.begin(), light_path.end(),
                                               [&](const LightVertex& y) {
                                                 return y.depth + z.depth + 1 <= b.max_depth;
                                               }) -
                          light_path.begin());
  Color l;
  if (n <= static_cast<size_t>(kMaxConnections)) {
    for (size_t i = 0; i < n; ++i) l += connect(b, z, light_path[i], rays, sink, pixel, 1.0f);
    return l;
  }
  sampler.seek(dim + dims::kSpare);
  const double u = sampler.next_1d(), stride = static_cast<double>(n) / kMaxConnections;
  const float scale = static_cast<float>(stride);
  for (int k = 0; k < kMaxConnections; ++k) {
    const size_t i = std::min(n - 1, static_cast<size_t>((k + u) * stride));
    l += connect(b, z, light_path[i], rays, sink, pixel, scale);
  }
  return l;
}

/// Every strategy at a non-specular camera vertex: next-event estimation, the connections to
/// the light path's vertices, merging.
Color vertex_strategies(const BidirSetup& b, const CameraVertex& z, Sampler& sampler, uint32_t dim,
                        std::span<const LightVertex> light_path, RayCounts& rays,
                        StrategySink* sink, uint32_t pixel) {
  Color l;
  if (b.connect) {
    l += next_event(b, z, sampler, dim, rays, sink, pixel);
    l += connect_light_path(b, z, sampler, dim, light_path, rays, sink, pixel);
  }
  if (b.merge && b.grid) l += merge(b, z, sampler, dim, rays);
  return l;
}

/// The emitter seen directly is made by two strategies only, the camera ray (0, 2) and the
/// emission point connected to the camera (1, 1), so any partition of unity between them is
/// unbiased. The power heuristic gives it to (1, 1) for almost any light (one light path per
/// camera sample lands on the light's silhouette far more densely than camera rays do), which
/// is right at the silhouette's edges and wherever the light is smaller than a pixel, but
/// inside the silhouette the camera ray is exact and light tracing is not. So a pixel whose
/// footprint on the light's plane lies wholly inside the light's triangle is the camera's
/// (weight 1); elsewhere the power heuristic decides. The test is a function of the path
/// alone (the light point fixes the pixel), so both strategies agree on it.
/// Whether the ray r meets area light l's triangle (inclusive).
bool ray_meets_triangle(const Ray& r, const Light& l) {
  const Vec3 n = cross(l.e1, l.e2);  // unnormalised: barycentrics by ratios of its projections
  const float den = dot(r.d, n), n2 = dot(n, n);
  if (!(std::fabs(den) > 0)) return false;
  const float t = dot(l.p0 - r.o, n) / den;
  const Vec3 q = r.o + r.d * t - l.p0;
  const float u = dot(cross(q, l.e2), n) / n2, v = dot(cross(l.e1, q), n) / n2;
  return t > 0 && u >= 0 && v >= 0 && u + v <= 1;
}

/// `light` is the area light (LightSet index) that y lies on.
bool pixel_inside_emitter(const BidirSetup& b, int light, Vec3 y) {
  const auto c = b.camera.connect(y);
  if (!c || light < 0 || static_cast<size_t>(light) >= b.neighbours.size()) return false;
  const std::vector<Light>& lights = b.scene.lights().lights();
  const float px = std::floor(c->raster.x), py = std::floor(c->raster.y);
  for (int corner = 0; corner < 4; ++corner) {
    const Ray r = b.camera.generate({px + (corner & 1), py + (corner >> 1)});
    bool inside = ray_meets_triangle(r, lights[light]);
    for (int k = 0; k < 3 && !inside; ++k) {
      const int other = b.neighbours[light][k];
      inside = other >= 0 && ray_meets_triangle(r, lights[other]);
    }
    if (!inside) return false;
  }
  return true;
}

/// The MIS weight of emission the camera path found (s = 0) after `depth` bounces, with the
/// emitter's densities; at depth 0 `inside` says that the pixel lies inside the light.
float emission_weight(const BidirSetup& b, const SubpathMis& m, bool specular_path, int depth,
                      EmitterDensity e, bool inside = false) {
  // Merging alone cannot find light through ideal specular chains only: emission counts
  // there, and nowhere else (merging brings the rest).
  if (!b.connect) return specular_path ? 1.0f : 0.0f;
  if (depth == 0 && inside) return 1.0f;
  return weight_of(term(e.direct) * m.vcm + term(e.emission) * m.vc);
}

/// s = 0 at a surface: emission leaving the hit toward the previous camera vertex.
Color surface_emission(const BidirSetup& b, const SurfaceHit& hit, Vec3 wo, const SubpathMis& m,
                       bool specular_path, Color beta, int depth, StrategySink* sink,
                       uint32_t pixel) {
  const Color le = b.scene.emitted(hit, wo);
  if (is_black(le)) return {};
  EmitterDensity e;
  e.direct = b.scene.lights().pdf_area_point(hit.prim);
  e.emission = e.direct * std::max(dot(wo, hit.ng), 0.0f) * kInvPi;
  bool inside = false;
  if (depth == 0 && b.connect) {
    const int li = b.scene.lights().area_light_of(hit.prim);
    inside = pixel_inside_emitter(b, li, hit.p);
  }
  const float w = emission_weight(b, m, specular_path, depth, e, inside);
  const Color c = beta * le;
  if (sink) sink->add(0, depth + 2, pixel, c, w);
  return c * w;
}

/// s = 0 at infinity: the camera path left the scene (the MIS quantities before arrival).
Color background_emission(const BidirSetup& b, const SubpathMis& m, bool specular_path, Color beta,
                          int depth, StrategySink* sink, uint32_t pixel) {
  const Color bg = b.scene.background();
  if (is_black(bg)) return {};
  EmitterDensity e;
  if (depth > 0) {  // the camera seeing the environment has no other strategy
    const LightSet& lights = b.scene.lights();
    e.direct = lights.pdf_li_environment();
    e.emission = e.direct / (kPi * sqr(lights.emission_radius()));
  }
  const float w = emission_weight(b, m, specular_path, depth, e);
  const Color c = beta * bg;
  if (sink) sink->add(0, depth + 2, pixel, c, w);
  return c * w;
}

/// t = 1: a light vertex at a surface, connected to the camera.
void connect_to_camera(const BidirSetup& b, const SurfaceHit& hit, const Shading& sh, Vec3 wo,
                       Color beta, const SubpathMis& m, int depth, RayCounts& rays,
                       std::vector<Splat>& splats, StrategySink* sink) {
  const PerspectiveCamera& camera = b.camera;
  const auto c = camera.connect(hit.p);
  if (!c) return;
  const auto t = toward(sh, wo, sh.frame.to_local(wo), c->wi);
  if (!t) return;
  const float cos_y = std::fabs(dot(c->wi, sh.ng));
  const double camera_picks_y = static_cast<double>(camera.pdf_direction(-c->wi)) * cos_y /
                                (static_cast<double>(c->dist) * c->dist);
  const double w_light = term(camera_picks_y) * (b.vm_factor + m.vcm + m.vc * term(t->pdf_rev));
  const Color v = beta * t->f * (shading_correction(wo, c->wi, sh.ng, sh.frame.n) * c->importance);
  if (is_black(v)) return;
  ++rays.shadow;
  if (b.scene.occluded(Scene::spawn_to(hit, camera.position()))) return;
  const float w = weight_of(w_light);
  const int x = static_cast<int>(c->raster.x), y = static_cast<int>(c->raster.y);
  const uint32_t pixel = static_cast<uint32_t>(y * camera.width() + x);
  if (sink) sink->add(depth + 1, 1, pixel, v, w);
  splats.push_back({pixel, v * w});
}

/// (s, t) = (1, 1): an area light's emission point connected to the camera (weighted against
/// the camera ray as pixel_inside_emitter says).
void emitter_to_camera(const BidirSetup& b, const EmissionSample& e, double direct, RayCounts& rays,
                       std::vector<Splat>& splats, StrategySink* sink) {
  const PerspectiveCamera& camera = b.camera;
  const auto c = camera.connect(e.ray.o);
  if (!c) return;
  const float cos_l = dot(e.n, c->wi);
  if (!(cos_l > 0)) return;
  const double camera_picks_y = static_cast<double>(camera.pdf_direction(-c->wi)) * cos_l /
                                (static_cast<double>(c->dist) * c->dist);
  const Color v = e.le * (cos_l * c->importance / e.pdf_pos);
  ++rays.shadow;
  if (b.scene.occluded(Ray{e.ray.o, c->wi, c->dist * (1 - 1e-4f)})) return;
  const float w = pixel_inside_emitter(b, static_cast<int>(e.light), e.ray.o)
                      ? 0.0f
                      : weight_of(term(camera_picks_y / direct));
  const int x = static_cast<int>(c->raster.x), y = static_cast<int>(c->raster.y);
  const uint32_t pixel = static_cast<uint32_t>(y * camera.width() + x);
  if (sink) sink->add(1, 1, pixel, v, w);
  splats.push_back({pixel, v * w});
}

/// The light subpath's start: the emission sample, its flux and its MIS quantities.
struct LightStart {
  EmissionSample e;
  SubpathMis mis;
  bool finite = true;
};
std::optional<LightStart> start_light_path(const BidirSetup& b, Sampler& sampler) {
  const LightSet& lights = b.scene.lights();
  const uint32_t dim = dims::bounce(1);
  sampler.seek(dim + dims::kLightChoice);
  const float u_choice = sampler.next_1d();
  const Vec2 u_pos = sampler.next_2d();
  sampler.seek(dim + dims::kBsdfDir);
  const Vec2 u_dir = sampler.next_2d();
  const auto e = lights.sample_le(u_choice, u_pos, u_dir);
  if (!e || is_black(e->weight) || !is_finite(e->weight) || !(e->pdf_pos > 0) || !(e->pdf_dir > 0))
    return std::nullopt;
  const Light& light = lights.lights()[e->light];
  const double disc = kPi * sqr(lights.emission_radius());
  LightStart s{*e, {}, true};
  double direct = e->pdf_pos;  // area, point and spot lights: the choice / area, or the choice
  float cos_light = 1;         // infinitely far lights: their density is per projected area
  bool delta = e->delta_pos;
  switch (light.kind) {
    case LightKind::Area:
      cos_light = std::max(dot(e->n, e->ray.d), 0.0f);
      break;
    case LightKind::Directional:
      direct = e->pdf_pos * disc;
      delta = true;
      s.finite = false;
      break;
    case LightKind::Environment:
      direct = e->pdf_pos * disc * warp::uniform_sphere_pdf({});
      s.finite = false;
      break;
    default:
      break;
  }
  const double emission = static_cast<double>(e->pdf_pos) * e->pdf_dir;
  s.mis.vcm = term(direct / emission);
  s.mis.vc = delta ? 0.0 : term(cos_light / emission);
  s.mis.vm = s.mis.vc * b.vc_factor;
  return s;
}

/// The light subpath leaves its vertex at `depth` by a BSDF sample (importance transport,
/// adjoint shading-normal correction, importance_roulette from rr_depth on: the flux never
/// grows); the new direction, or nullopt when the path ends.
std::optional<Vec3> scatter_light(const BidirSetup& b, const Shading& sh, Vec3 wo, Sampler& sampler,
                                  int depth, Color& beta, SubpathMis& mis, int& delta_run) {
  const uint32_t dim = dims::bounce(2 * static_cast<uint32_t>(depth) + 1);
  const Vec3 wo_local = sh.frame.to_local(wo);
  const auto ws =
      usable_sample(sh, wo, sh.bsdf.sample(wo_local, sampler, dim, Transport::Importance));
  if (!ws) return std::nullopt;
  const Color w = ws->s.weight * shading_correction(wo, ws->wi, sh.ng, sh.frame.n);
  const float pdf_rev = ws->s.delta ? ws->s.pdf : sh.bsdf.pdf(ws->s.wi, wo_local);
  leave(mis, b, ws->s.pdf, pdf_rev, std::fabs(dot(ws->wi, sh.ng)), ws->s.delta);
  if (depth >= b.rr_depth) {
    const auto factor = importance_roulette(w, [&] {
      sampler.seek(dim + dims::kRoulette);
      return sampler.next_1d();
    });
    if (!factor) return std::nullopt;
    beta *= *factor;
  } else {
    beta *= w;
  }
  if (!is_finite(beta) || specular_chain_ends(delta_run, ws->s.delta)) return std::nullopt;
  return ws->wi;
}

}  // namespace

void BidirSetup::set_neighbours() {
  const std::vector<Light>& lights = scene.lights().lights();
  neighbours.assign(lights.size(), {-1, -1, -1});
  // Edges by their two end points (in either order), for the area lights only.
  auto key = [](Vec3 a, Vec3 b) {
    if (std::tie(b.x, b.y, b.z) < std::tie(a.x, a.y, a.z)) std::swap(a, b);
    return std::array<float, 6>{a.x, a.y, a.z, b.x, b.y, b.z};
  };
  std::map<std::array<float, 6>, std::vector<int>> edges;
  for (size_t i = 0; i < lights.size(); ++i) {
    const Light& l = lights[i];
    if (l.kind != LightKind::Area) continue;
    const Vec3 p[3] = {l.p0, l.p0 + l.e1, l.p0 + l.e2};
    for (int e = 0; e < 3; ++e) edges[key(p[e], p[(e + 1) % 3])].push_back(static_cast<int>(i));
  }
  for (const auto& [edge, ls] : edges)
    for (int a : ls)
      for (int other : ls) {
        const Light &la = lights[a], &lb = lights[other];
        if (other == a || !(dot(la.ng, lb.ng) > 0.99999f) || !(la.radiance == lb.radiance))
          continue;
        std::array<int, 3>& n = neighbours[a];
        for (int& slot : n)
          if (slot == -1 || slot == other) {
            slot = other;
            break;
          }
      }
}

void BidirSetup::set_merging(float r, double light_paths) {
  radius = r;
  const double eta = kPi * static_cast<double>(r) * r * light_paths;
  vm_factor = merge && !merge_first ? term(eta) : 0.0;
  vc_factor = merge && connect ? term(1 / eta) : 0.0;
  merge_scale = 1 / eta;
}

void trace_light_path(const BidirSetup& b, Sampler& sampler, std::vector<LightVertex>& vertices,
                      std::vector<Splat>& splats, RayCounts& rays, StrategySink* sink) {
  auto start = start_light_path(b, sampler);
  if (!start) return;
  const EmissionSample& e = start->e;
  SubpathMis mis = start->mis;
  if (b.connect && b.scene.lights().lights()[e.light].kind == LightKind::Area)
    emitter_to_camera(b, e, e.pdf_pos, rays, splats, sink);
  Color beta = e.weight;
  Ray ray = e.ray;
  int delta_run = 0;  // ideal specular bounces in a row (specular_chain_ends)
  for (int depth = 1; depth <= b.max_depth; ++depth) {
    ++rays.bounce;
    const auto hit = b.scene.intersect(ray);
    if (!hit) return;
    const Vec3 wo = -ray.d;
    arrive(mis, hit->t, std::fabs(dot(wo, hit->ng)), depth > 1 || start->finite);
    const Shading sh = shade(b.scene, *hit, wo);
    if (!sh.bsdf.is_delta()) {
      if (b.connect || b.merge)
        vertices.push_back(
            {hit->p, hit->p_error.x, sh.ng, sh.frame.n, wo, beta, sh.bsdf, mis, depth});
      if (b.connect) connect_to_camera(b, *hit, sh, wo, beta, mis, depth, rays, splats, sink);
    }
    if (depth >= b.max_depth) return;
    const auto wi = scatter_light(b, sh, wo, sampler, depth, beta, mis, delta_run);
    if (!wi) return;
    ray = Scene::spawn(*hit, *wi);
  }
}

Color trace_camera_path(const BidirSetup& b, const Ray& camera_ray, Sampler& sampler,
                        std::span<const LightVertex> light_path, uint32_t pixel, RayCounts& rays,
                        StrategySink* sink) {
  const float pdf_camera = b.camera.pdf_direction(camera_ray.d);
  if (!(pdf_camera > 0)) return {};
  SubpathMis mis;
  mis.vcm = term(1.0 / pdf_camera);  // the light path connected to the camera (t = 1)
  Color l, beta(1.0f);
  float eta_scale = 1;
  bool specular_path = true;  // no non-specular bounce yet
  int delta_run = 0;          // ideal specular bounces in a row (specular_chain_ends)
  Ray ray = camera_ray;
  for (int depth = 0;; ++depth) {
    if (depth > 0) ++rays.bounce;
    const auto hit = b.scene.intersect(ray);
    if (!hit) return l + background_emission(b, mis, specular_path, beta, depth, sink, pixel);
    const Vec3 wo = -ray.d;
    arrive(mis, hit->t, std::fabs(dot(wo, hit->ng)), true);
    l += surface_emission(b, *hit, wo, mis, specular_path, beta, depth, sink, pixel);
    if (depth >= b.max_depth) return l;
    const Shading sh = shade(b.scene, *hit, wo);
    const uint32_t dim = dims::bounce(2 * static_cast<uint32_t>(depth));
    const CameraVertex z{*hit, sh, wo, sh.frame.to_local(wo), beta, mis, depth};
    if (!sh.bsdf.is_delta()) {
      l += vertex_strategies(b, z, sampler, dim, light_path, rays, sink, pixel);
      if (b.merge_first) return l;  // ppm: the first non-specular vertex is the last
    }
    const auto next = continue_path(sh, wo, sampler, dim, depth, b.rr_depth, beta, eta_scale);
    if (!next || specular_chain_ends(delta_run, next->delta)) return l;
    const float pdf_rev =
        next->delta ? next->pdf : sh.bsdf.pdf(sh.frame.to_local(next->wi), z.wo_local);
    leave(mis, b, next->pdf, pdf_rev, std::fabs(dot(next->wi, sh.ng)), next->delta);
    specular_path = specular_path && next->delta;
    beta = next->beta;
    eta_scale = next->eta_scale;
    ray = Scene::spawn(*hit, next->wi);
  }
}

Color bdpt_sample(const BidirSetup& b, Sampler& sampler, Vec2 raster, uint32_t pixel,
                  std::vector<LightVertex>& scratch, std::vector<Splat>& splats, RayCounts& rays,
                  StrategySink* sink) {
  scratch.clear();
  trace_light_path(b, sampler, scratch, splats, rays, sink);
  return trace_camera_path(b, b.camera.generate(raster), sampler, scratch, pixel, rays, sink);
}

}  // namespace caustic
