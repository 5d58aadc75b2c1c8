// The path tracer's lane engine: path_li_one (passes/path.cpp) for up to 16 paths at once.
//
// Up to 16 paths (camera samples, two packets' worth) advance together, one vertex per step,
// path k in lane k of structure-of-arrays state: its ray (in Embree's packet layout), its hit
// (HitLanes), its throughput. Each step runs the stages of LaneEngine in order:
//   classify      every live path adds the emission it found and is sorted into the
//                 four-lane (Lambertian) code or the one-path code;
//   draw_numbers  the step's random numbers for all of them in one batch;
//   pick_lights   the light each Lambertian path samples (area lights stay in the lanes);
//   lambert_step  Lambertian vertices, four lanes at a time: shade, sample an area light,
//                 sample the cosine lobe and continue;
//   one_path_step paths at other BSDFs (glass, mirror, glossy) and light samples of punctual
//                 or environment lights, one path at a time with the scalar helpers;
//   trace_shadows the step's shadow rays, packed into whole packets;
//   compact       the continuing paths move to the first lanes, so that their bounce rays
//                 fill whole packets too, and are traced.
// A path's arithmetic and random numbers are those of path_li_one tracing it alone (the
// four-lane code rounds as the scalar code does; a batch gives each sample what start, seek
// and next_* would), so a packet's result does not depend on its other paths.
#include <array>
#include <bit>
#include <cstring>
#include <new>
#include <stdexcept>

#include "core/simd.h"
#include "passes/estimators.h"
#include "passes/shading.h"

namespace caustic {
namespace {

using simd::F4;
using simd::I4;
using simd::V3;

constexpr size_t kPacket = Scene::kPacketSize;
/// Paths advanced together: two packets' worth, so that after each step the continuing paths
/// can be packed into whole packets.
constexpr size_t kLanes = 2 * kPacket;

/// What a path carries from one vertex to the next, by lane.
struct PathLanes {
  alignas(16) float beta_x[kLanes], beta_y[kLanes], beta_z[kLanes];
  alignas(16) float prev_pdf[kLanes], prev_px[kLanes], prev_py[kLanes], prev_pz[kLanes];
  alignas(16) float eta_scale[kLanes];  // continue_path's eta_scale (Russian roulette in glass)
  int delta_run[kLanes];                // ideal specular bounces in a row (specular_chain_ends)
  uint32_t prev_delta = 0;              // bit k: path k's last bounce was an ideal specular one
  Color beta(size_t k) const { return {beta_x[k], beta_y[k], beta_z[k]}; }
  void set_beta(size_t k, Color b) { beta_x[k] = b.x, beta_y[k] = b.y, beta_z[k] = b.z; }
};

/// One step's inputs to the four-lane code, by lane, as pointers to where they are (a record
/// of zeros for lanes that do not read them): the numbers, the Lambertian colour, and the area
/// light the light sample picked, with its choice probability. The vectors are built straight
/// from these (not loaded from lane-by-lane stores just made, which stalls).
struct StepLanes {
  std::array<const BounceNumbers*, kLanes> u;
  std::array<const Color*, kLanes> color;
  std::array<const Light*, kLanes> light;
  std::array<float, kLanes> pmf;
  std::array<Vec2, kLanes> light_u;    // the point's numbers after the light choice
  std::array<Color, kLanes> textured;  // colours of textured Lambertian hits
};

/// The value f(record of lane k) for lanes g..g+3.
template <typename T, typename F>
F4 lanes4(const std::array<const T*, kLanes>& r, size_t g, F f) {
  return F4{f(*r[g]), f(*r[g + 1]), f(*r[g + 2]), f(*r[g + 3])};
}
template <typename T>
V3 lanes4(const std::array<const T*, kLanes>& r, size_t g, Vec3 T::*field) {
  return simd::gather(r[g]->*field, r[g + 1]->*field, r[g + 2]->*field, r[g + 3]->*field);
}
V3 lanes4(const std::array<const Color*, kLanes>& r, size_t g) {
  return simd::gather(*r[g], *r[g + 1], *r[g + 2], *r[g + 3]);
}

/// offset_ray_origin (core/scene.h) lane by lane; err is the isotropic error bound.
V3 offset_origin(V3 p, F4 err, V3 ng, V3 w) {
  const V3 an = simd::abs(ng);
  F4 d =
      (simd::dot(an, V3{err, err, err}) + simd::dot(an, simd::abs(p)) * 0x1p-23f) * (1 + 0x1p-21f);
  d = simd::dot(w, ng) < 0 ? simd::neg(d) : d;
  return p + ng * d;
}

void store_ray(RTCRay8& r, size_t k, const Ray& ray) {
  r.org_x[k] = ray.o.x, r.org_y[k] = ray.o.y, r.org_z[k] = ray.o.z;
  r.dir_x[k] = ray.d.x, r.dir_y[k] = ray.d.y, r.dir_z[k] = ray.d.z;
  r.tfar[k] = ray.tmax;
}

/// Copies lane i of `a` to lane j of `d` (origin, direction, tfar).
void copy_ray_lane(const RTCRay8& a, size_t i, RTCRay8& d, size_t j) {
  d.org_x[j] = a.org_x[i], d.org_y[j] = a.org_y[i], d.org_z[j] = a.org_z[i];
  d.dir_x[j] = a.dir_x[i], d.dir_y[j] = a.dir_y[i], d.dir_z[j] = a.dir_z[i];
  d.tfar[j] = a.tfar[i];
}

/// The lanes' state, one record per thread, set up once: path k's ray is lane k % 8 of packet
/// k / 8 (Embree's layout; after tracing it holds the hit); shadow rays likewise, packed
/// densely into `dense` before tracing. Embree's fields that never change (tnear, mask, flags,
/// time) are set here, and every lane holds finite values, so that the four-lane code never
/// reads uninitialised memory in lanes without a path.
struct LaneState {
  std::array<RTCRayHit8, 2> rh;
  std::array<RTCRay8, 2> sr, dense;
  HitLanes hit;
  PathLanes path;
  StepLanes st;                         // (kept here, not zeroed again on every call)
  std::array<BounceNumbers, kLanes> u;  // the step's numbers, by active path
  LaneState() {
    std::memset(static_cast<void*>(this), 0, sizeof *this);
    for (RTCRay8* r : {&rh[0].ray, &rh[1].ray, &sr[0], &sr[1], &dense[0], &dense[1]})
      for (size_t l = 0; l < kPacket; ++l) {
        r->tfar[l] = kInf;
        r->mask[l] = ~0u;
      }
  }
};

/// A path at another BSDF (or at a Lambertian one whose light sample is not an area light),
/// for the one-path code: its hit, shading, wo and throughput (built in place when needed:
/// the four-lane code overwrites the lanes' rays and throughputs).
struct OnePath {
  SurfaceHit hit;
  Shading sh;
  Vec3 wo;
  Color beta;
};

class LaneEngine {
 public:
  LaneEngine(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
             RayCounts& rays)
      : scene_(ctx.scene),
        lights_(ctx.scene.lights()),
        o_(ctx.options),
        samples_(samples),
        sampler_(sampler),
        rays_(rays),
        s_(state()) {}

  void run() {
    start();
    for (int depth = 0;; ++depth) {
      if (classify(depth) == 0) break;
      draw_numbers(depth);
      pick_lights();
      nexts_ = shadows_ = 0;
      for (size_t g = 0; g < kLanes; g += 4)
        if (lambert_ >> g & 0xfu) lambert_step(g, depth);
      one_path_step(depth);
      trace_shadows();
      if (nexts_ == 0) break;
      compact();
    }
  }

 private:
  static LaneState& state() {
    thread_local LaneState s;
    return s;
  }
  RTCRay8& ray(size_t k) { return s_.rh[k / kPacket].ray; }
  Vec3 ray_dir(size_t k) {
    const RTCRay8& r = ray(k);
    const size_t l = k % kPacket;
    return Vec3(r.dir_x[l], r.dir_y[l], r.dir_z[l]);
  }
  /// Whether a path at a surface with BSDF b samples a light (next-event estimation).
  bool samples_light(const Bsdf& b) const { return !b.is_delta() && o_.strategy != Strategy::Bsdf; }
  OnePath& one_path(size_t k, Vec3 wo) {
    OnePath& q = one_slot_[k].p;
    q.hit = s_.hit.get(k);
    ::new (&q.sh) Shading(shade(scene_, q.hit, wo));  // in place (see shade)
    q.wo = wo;
    q.beta = s_.path.beta(k);
    return q;
  }

  void start();
  size_t classify(int depth);
  void draw_numbers(int depth);
  void pick_lights();
  void lambert_step(size_t g, int depth);
  void lambert_light_sample(size_t g, const simd::Frame4& frame, V3 p, F4 err, V3 hng, V3 ng, V3 wo,
                            V3 color, V3 beta);
  void one_path_step(int depth);
  void trace_shadows();
  void compact();

  const Scene& scene_;
  const LightSet& lights_;
  const RenderOptions& o_;
  std::span<CameraSample> samples_;
  Sampler& sampler_;
  RayCounts& rays_;
  LaneState& s_;

  std::array<uint8_t, kLanes> sample_of_;  // the sample path k traces (paths move as others end)
  alignas(16) float shadow_x_[kLanes], shadow_y_[kLanes], shadow_z_[kLanes];  // shadow values
  union OneSlot {
    OneSlot() {}
    OnePath p;
  };
  std::array<OneSlot, kLanes> one_slot_;
  std::array<size_t, kLanes> lane_;   // lane of the a-th active path
  std::array<SampleId, kLanes> ids_;  // its sample
  size_t active_ = 0;
  uint32_t alive_ = 0;
  uint32_t want_ = 0;                 // BounceNumbers groups some path reads this step
  uint32_t lambert_ = 0, other_ = 0;  // lanes at a Lambertian BSDF / at another one
  uint32_t area_nee_ = 0, one_nee_ = 0, shadows_ = 0, nexts_ = 0;
};

/// Sets up the lanes for the samples and traces their camera rays (those not traced yet) as
/// coherent packets.
void LaneEngine::start() {
  const size_t n = samples_.size();
  PathLanes& path = s_.path;
  for (size_t k = 0; k < n; ++k) {
    path.set_beta(k, Color(1.0f));
    path.eta_scale[k] = 1;
    path.delta_run[k] = 0;
    path.prev_pdf[k] = path.prev_px[k] = path.prev_py[k] = path.prev_pz[k] = 0;
    sample_of_[k] = static_cast<uint8_t>(k);
  }
  s_.hit.valid = 0;
  static const BounceNumbers kNoNumbers;
  static const Color kNoColor;
  static const Light kNoLight;
  StepLanes& st = s_.st;
  st.u.fill(&kNoNumbers);
  st.color.fill(&kNoColor);
  st.light.fill(&kNoLight);
  st.pmf.fill(0);
  st.light_u.fill(Vec2());
  uint32_t untraced = 0;  // camera rays to trace here, as coherent packets of 8 samples
  for (size_t k = 0; k < n; ++k) {
    store_ray(ray(k), k % kPacket, samples_[k].ray);
    if (!samples_[k].traced)
      untraced |= 1u << k;
    else if (samples_[k].hit)
      s_.hit.set(k, *samples_[k].hit);
    samples_[k].radiance = Color();
  }
  for (size_t b = 0; b < 2; ++b)
    scene_.intersect_lanes(s_.rh[b], untraced >> (kPacket * b) & 0xffu, s_.hit,
                           /*coherent=*/true, kPacket * b);
  alive_ = (1u << n) - 1;
  path.prev_delta = alive_;
}

/// Emission found by the last step's rays, and which paths go on, by which code. Returns the
/// number of active paths.
size_t LaneEngine::classify(int depth) {
  HitLanes& hit = s_.hit;
  PathLanes& path = s_.path;
  StepLanes& st = s_.st;
  want_ = plays_roulette(depth, o_.rr_depth, o_.termination) ? BounceNumbers::kRoulette : 0u;
  lambert_ = other_ = 0;
  active_ = 0;
  for (uint32_t live = alive_; live != 0; live &= live - 1) {
    const size_t k = static_cast<size_t>(std::countr_zero(live));
    const uint32_t bit = 1u << k;
    Color& l = samples_[sample_of_[k]].radiance;
    const bool prev_delta = path.prev_delta & bit;
    if (!(hit.valid & bit)) {
      const Color bg = scene_.background();
      if (!is_black(bg))
        l += path.beta(k) * bg * emission_weight(o_.strategy, prev_delta, path.prev_pdf[k], [&] {
               return lights_.pdf_li_environment();
             });
      alive_ &= ~bit;
      continue;
    }
    const Vec3 wo = -ray_dir(k);
    const Vec3 ng(hit.ngx[k], hit.ngy[k], hit.ngz[k]);
    const Scene::ShadingMaterial& sm = scene_.shading_material(hit.material[k]);
    if (const Color le = scene_.emitted(hit.material[k], ng, wo); !is_black(le)) {
      const Vec3 p(hit.px[k], hit.py[k], hit.pz[k]);
      const Vec3 prev_p(path.prev_px[k], path.prev_py[k], path.prev_pz[k]);
      l += path.beta(k) * le * emission_weight(o_.strategy, prev_delta, path.prev_pdf[k], [&] {
             return lights_.pdf_li_area(prev_p, hit.prim[k], p, ng);
           });
    }
    if (depth >= o_.max_depth) {
      alive_ &= ~bit;
      continue;
    }
    if (sm.bsdf.kind == MaterialKind::Lambertian) {
      if (scene_.textured(hit.material[k], hit.prim[k])) {
        st.textured[k] = scene_.bsdf(hit.get(k)).color;
        st.color[k] = &st.textured[k];
      } else {
        st.color[k] = &sm.bsdf.color;
      }
      lambert_ |= bit;
      if (samples_light(sm.bsdf)) want_ |= BounceNumbers::kLight;
      want_ |= BounceNumbers::kDir;
    } else {
      const Bsdf& b = one_path(k, wo).sh.bsdf;
      if (samples_light(b)) want_ |= BounceNumbers::kLight;
      if (b.uses_lobe_choice()) want_ |= BounceNumbers::kLobe;
      if (b.uses_direction()) want_ |= BounceNumbers::kDir;
      other_ |= bit;
    }
    ids_[active_] = samples_[sample_of_[k]].id;
    lane_[active_++] = k;
  }
  return active_;
}

/// The step's random numbers, drawn for all active paths at once: the groups some path reads
/// (a value is a pure function of sample and dimension: drawing one a path ignores changes
/// nothing).
void LaneEngine::draw_numbers(int depth) {
  sampler_.batch_bounce(std::span(ids_.data(), active_), dims::bounce(static_cast<uint32_t>(depth)),
                        s_.u, want_);
}

/// Light picks of the Lambertian paths: area lights go to the four-lane code, the others
/// (punctual, environment) to the one-path code.
void LaneEngine::pick_lights() {
  StepLanes& st = s_.st;
  area_nee_ = one_nee_ = 0;
  for (size_t a = 0; a < active_; ++a) {
    const size_t k = lane_[a];
    const uint32_t bit = 1u << k;
    st.u[k] = &s_.u[a];
    if (!(lambert_ & bit) || o_.strategy == Strategy::Bsdf || lights_.empty()) continue;
    const LightSet::Choice pick = lights_.choose_nonempty(s_.u[a].light_point);
    const Light& li = lights_.lights()[pick.pick.index];
    if (li.kind != LightKind::Area) {
      one_path(k, -ray_dir(k));
      one_nee_ |= bit;
      continue;
    }
    st.light[k] = &li;
    st.pmf[k] = pick.pick.pmf;
    st.light_u[k] = pick.u;
    area_nee_ |= bit;
  }
}

/// Lambertian vertices of lanes g..g+3: shade (turn the normals toward wo), sample an area
/// light, sample the cosine lobe and continue (continue_path). Each line mirrors the scalar
/// code it stands for. Stores go to all four lanes: the other lanes' paths have ended, or the
/// one-path code replaces what they get.
void LaneEngine::lambert_step(size_t g, int depth) {
  HitLanes& hit = s_.hit;
  PathLanes& path = s_.path;
  const uint32_t lam = lambert_ >> g & 0xfu;
  const V3 p = simd::load(hit.px + g, hit.py + g, hit.pz + g);
  const F4 err = simd::load(hit.err + g);
  const V3 hng = simd::load(hit.ngx + g, hit.ngy + g, hit.ngz + g);
  const V3 hns = simd::load(hit.nsx + g, hit.nsy + g, hit.nsz + g);
  RTCRay8& next = ray(g);  // lanes g..g+3 of one packet
  const size_t l = g % kPacket;
  const V3 wo = simd::neg(simd::load(next.dir_x + l, next.dir_y + l, next.dir_z + l));
  const I4 flip = simd::dot(wo, hng) < 0;  // shade()
  const V3 ng = simd::select(flip, simd::neg(hng), hng);
  const simd::Frame4 frame(simd::select(flip, simd::neg(hns), hns));
  const V3 color = lanes4(s_.st.color, g);
  const V3 beta = simd::load(path.beta_x + g, path.beta_y + g, path.beta_z + g);
  if (area_nee_ >> g & 0xfu) lambert_light_sample(g, frame, p, err, hng, ng, wo, color, beta);

  // Bsdf::sample (warp::cosine_hemisphere over warp::concentric_disc), then continue_path.
  const StepLanes& st = s_.st;
  const V3 wo_l = frame.to_local(wo);
  const I4 wo_below = wo_l.z < 0;
  const F4 a = 2.0f * lanes4(st.u, g, [](const BounceNumbers& n) { return n.dir.x; }) - 1.0f;
  const F4 b = 2.0f * lanes4(st.u, g, [](const BounceNumbers& n) { return n.dir.y; }) - 1.0f;
  const I4 centre = (a == 0) & (b == 0);
  const I4 side = simd::abs(a) > simd::abs(b);
  const F4 r = side ? a : b, rest = side ? b : a;
  const auto cs = warp::cos_sin_quarter((kPi / 4) * (rest / r));
  const F4 dx = centre ? simd::splat(0.0f) : r * (side ? cs.c : cs.s);
  const F4 dy = centre ? simd::splat(0.0f) : r * (side ? cs.s : cs.c);
  const F4 z = simd::sqrt(simd::max(1.0f - dx * dx - dy * dy, simd::splat(0.0f)));
  const F4 pdf = z > 0 ? z * kInvPi : simd::splat(0.0f);
  I4 ok = pdf > 0;
  ok &= ~simd::is_black(color);
  const V3 wi = frame.to_world(V3{dx, dy, wo_below ? simd::neg(z) : z});
  ok &= simd::dot(wo, ng) * simd::dot(wi, ng) > 0;  // geometric_ok
  V3 nb = beta * color;
  if (depth + 1 >= o_.rr_depth) {
    const F4 eta_scale = simd::load(path.eta_scale + g);  // (a Lambertian bounce keeps it)
    if (o_.termination == Termination::Fractional) {
      ok &= simd::max_component(nb) * eta_scale >= o_.fractional_threshold;
    } else {  // radiance_roulette (passes/shading.h)
      const F4 q = survival_probability(simd::max_component(nb) * eta_scale);
      ok &= survives(q, lanes4(st.u, g, [](const BounceNumbers& n) { return n.roulette; }));
      nb = simd::div(nb, q);
    }
  }
  const I4 m = simd::mask_of(lam) & ok;
  simd::store(path.beta_x + g, path.beta_y + g, path.beta_z + g, nb);
  simd::store(path.prev_pdf + g, pdf);
  simd::store(path.prev_px + g, path.prev_py + g, path.prev_pz + g, p);
  simd::store(next.org_x + l, next.org_y + l, next.org_z + l, offset_origin(p, err, hng, wi));
  simd::store(next.dir_x + l, next.dir_y + l, next.dir_z + l, wi);
  simd::store(next.tfar + l, simd::splat(kInf));
  const uint32_t go = simd::bits_of(m) << g;
  path.prev_delta &= ~go;
  for (uint32_t b = go; b != 0; b &= b - 1) path.delta_run[std::countr_zero(b)] = 0;
  nexts_ |= go;
}

/// LightSet::sample_li on an area light and sample_direct_light at a Lambertian BSDF (no
/// transmission) for lanes g..g+3, with Scene::spawn_to's shadow ray.
void LaneEngine::lambert_light_sample(size_t g, const simd::Frame4& frame, V3 p, F4 err, V3 hng,
                                      V3 ng, V3 wo, V3 color, V3 beta) {
  const StepLanes& st = s_.st;
  const uint32_t nee = area_nee_ >> g & 0xfu;
  RTCRay8& shadow = s_.sr[g / kPacket];
  const size_t l = g % kPacket;
  const V3 wo_l = frame.to_local(wo);
  const I4 wo_below = wo_l.z < 0;
  const F4 ux{st.light_u[g].x, st.light_u[g + 1].x, st.light_u[g + 2].x, st.light_u[g + 3].x};
  const F4 uy{st.light_u[g].y, st.light_u[g + 1].y, st.light_u[g + 2].y, st.light_u[g + 3].y};
  const I4 upper = uy > ux;  // warp::uniform_triangle
  const F4 b0 = upper ? ux * 0.5f : ux - uy * 0.5f;
  const F4 b1 = upper ? uy - ux * 0.5f : uy * 0.5f;
  const V3 l0 = lanes4(st.light, g, &Light::p0), e1 = lanes4(st.light, g, &Light::e1);
  const V3 e2 = lanes4(st.light, g, &Light::e2), ln = lanes4(st.light, g, &Light::ng);
  const V3 radiance = lanes4(st.light, g, &Light::radiance);
  const F4 l_err = lanes4(st.light, g, [](const Light& l) { return l.p_error; });
  const F4 area = lanes4(st.light, g, [](const Light& l) { return l.area; });
  const F4 pmf{st.pmf[g], st.pmf[g + 1], st.pmf[g + 2], st.pmf[g + 3]};
  const V3 pl = l0 + e1 * b1 + e2 * (1.0f - b0 - b1);
  const V3 d = pl - p;
  const F4 d2 = simd::dot(d, d);
  I4 ok = d2 > 0;
  const F4 dist = simd::sqrt(d2);
  const V3 wi = simd::div(d, dist);
  const F4 cos_l = simd::neg(simd::dot(ln, wi));
  ok &= ~(cos_l <= 0);
  const F4 pdf = pmf * d2 / (cos_l * area);
  ok &= ~simd::is_black(radiance) & (pdf > 0);
  ok &= ~(simd::dot(wi, ng) * simd::dot(wo, ng) < 0);
  const V3 wi_l = frame.to_local(wi);
  const F4 c = wo_below ? simd::neg(wi_l.z) : wi_l.z;
  const I4 front = c > 0;
  const V3 f = simd::select(front, color * (kInvPi * c), V3{});
  ok &= ~simd::is_black(f);
  const bool mis = o_.strategy == Strategy::Mis;
  const F4 w =
      mis ? power_heuristic(pdf, front ? c * kInvPi : simd::splat(0.0f)) : simd::splat(1.0f);
  // Scene::spawn_to(hit, pl, ln, l_err).
  const V3 origin = offset_origin(p, err, hng, pl - p);
  const V3 target = simd::select(l_err > 0, offset_origin(pl, l_err, ln, origin - pl), pl);
  const V3 to = target - origin;
  const F4 len = simd::sqrt(simd::dot(to, to));
  const I4 apart = len > 0;
  const I4 m = simd::mask_of(nee) & ok;
  simd::store(shadow.org_x + l, shadow.org_y + l, shadow.org_z + l, origin);
  simd::store(shadow.dir_x + l, shadow.dir_y + l, shadow.dir_z + l,
              simd::select(apart, simd::div(to, len), hng));
  simd::store(shadow.tfar + l, apart ? len * (1 - 1e-4f) : simd::splat(0.0f));
  simd::store(shadow_x_ + g, shadow_y_ + g, shadow_z_ + g, beta * (f * radiance * (w / pdf)));
  shadows_ |= simd::bits_of(m) << g;
}

/// One path at a time: light samples at other BSDFs and of other lights, continuations at
/// other BSDFs. (After the four-lane code, whose stores to these lanes they replace.)
void LaneEngine::one_path_step(int depth) {
  PathLanes& path = s_.path;
  const bool mis = o_.strategy == Strategy::Mis;
  for (size_t a = 0; a < active_; ++a) {
    const size_t k = lane_[a];
    const uint32_t bit = 1u << k;
    if (!((other_ | one_nee_) & bit)) continue;
    const OnePath& q = one_slot_[k].p;
    const BounceNumbers& u = s_.u[a];
    if (samples_light(q.sh.bsdf)) {
      if (auto c = sample_direct_light(scene_, q.hit, q.sh, q.wo, u.light_point, mis)) {
        store_ray(s_.sr[k / kPacket], k % kPacket, c->shadow);
        const Color v = q.beta * c->value;
        shadow_x_[k] = v.x, shadow_y_[k] = v.y, shadow_z_[k] = v.z;
        shadows_ |= bit;
      }
    }
    if (!(other_ & bit)) continue;
    const auto bs = q.sh.bsdf.sample(q.sh.frame.to_local(q.wo), u.lobe, u.dir, Transport::Radiance);
    auto next = continue_path(q.sh, q.wo, bs, u.roulette, depth, o_.rr_depth, q.beta,
                              path.eta_scale[k], o_.termination, o_.fractional_threshold);
    if (!next || specular_chain_ends(path.delta_run[k], next->delta)) continue;
    path.set_beta(k, next->beta);
    path.eta_scale[k] = next->eta_scale;
    path.prev_delta = next->delta ? path.prev_delta | bit : path.prev_delta & ~bit;
    path.prev_pdf[k] = next->pdf;
    path.prev_px[k] = q.hit.p.x, path.prev_py[k] = q.hit.p.y, path.prev_pz[k] = q.hit.p.z;
    store_ray(ray(k), k % kPacket, Scene::spawn(q.hit, next->wi));
    nexts_ |= bit;
  }
}

/// The step's shadow rays, packed into whole packets (dense lane j = the j-th path with one);
/// the unblocked ones add their values.
void LaneEngine::trace_shadows() {
  if (shadows_ == 0) return;
  rays_.shadow += static_cast<uint64_t>(std::popcount(shadows_));
  std::array<uint8_t, kLanes> from;
  size_t m = 0;
  for (uint32_t b = shadows_; b != 0; b &= b - 1, ++m) {
    const size_t k = static_cast<size_t>(std::countr_zero(b));
    copy_ray_lane(s_.sr[k / kPacket], k % kPacket, s_.dense[m / kPacket], m % kPacket);
    from[m] = static_cast<uint8_t>(k);
  }
  const uint32_t all = (1u << m) - 1;
  const uint32_t blocked = scene_.occluded_lanes(s_.dense[0], all & 0xffu) |
                           scene_.occluded_lanes(s_.dense[1], all >> kPacket) << kPacket;
  for (size_t j = 0; j < m; ++j) {
    if (blocked >> j & 1u) continue;
    const size_t k = from[j];
    samples_[sample_of_[k]].radiance += Color(shadow_x_[k], shadow_y_[k], shadow_z_[k]);
  }
}

/// The continuing paths move to the first lanes, in order, so that their rays fill whole
/// packets (path k's ray, throughput and last vertex go to lane `live`), and are traced.
void LaneEngine::compact() {
  PathLanes& path = s_.path;
  rays_.bounce += static_cast<uint64_t>(std::popcount(nexts_));
  size_t live = 0;
  uint32_t prev_delta = 0;
  for (uint32_t b = nexts_; b != 0; b &= b - 1, ++live) {
    const size_t k = static_cast<size_t>(std::countr_zero(b));
    prev_delta |= (path.prev_delta >> k & 1u) << live;
    if (k == live) continue;
    copy_ray_lane(ray(k), k % kPacket, ray(live), live % kPacket);
    path.set_beta(live, path.beta(k));
    path.eta_scale[live] = path.eta_scale[k];
    path.delta_run[live] = path.delta_run[k];
    path.prev_pdf[live] = path.prev_pdf[k];
    path.prev_px[live] = path.prev_px[k], path.prev_py[live] = path.prev_py[k],
    path.prev_pz[live] = path.prev_pz[k];
    sample_of_[live] = sample_of_[k];
  }
  path.prev_delta = prev_delta;
  alive_ = (1u << live) - 1;
  for (size_t b = 0; b < 2; ++b)
    scene_.intersect_lanes(s_.rh[b], alive_ >> (kPacket * b) & 0xffu, s_.hit, /*coherent=*/false,
                           kPacket * b);
}

}  // namespace

void path_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
             RayCounts& rays) {
  if (samples.size() > kLanes) throw std::invalid_argument("path_li: at most 16 samples at once");
  LaneEngine(ctx, samples, sampler, rays).run();
}

}  // namespace caustic
