// Path tracing: L (S|D)* E. Next-event estimation and BSDF sampling combined with the power
// heuristic (or either alone: RenderOptions::strategy); Russian roulette after rr_depth bounces
// with survival probability equal to the path throughput's largest channel (capped at 0.95), or
// fractional termination (RenderOptions::termination, biased).
//
// Up to 16 paths (camera samples, two packets' worth) advance together, one vertex per step,
// path k in lane k of structure-of-arrays state: its ray (in Embree's packet layout), its hit
// (HitLanes), its throughput. Each step: every live path adds the emission it found and is
// classified; the step's random numbers are drawn for all of them in one batch; Lambertian
// vertices, the common case, are shaded, light-sampled and continued four lanes at a time
// (core/simd.h); paths at other BSDFs (glass, mirror, glossy) and light samples of punctual
// or environment lights are handled one path at a time; the step's shadow rays are packed
// into whole packets and traced; the continuing paths move to the first lanes, so that their
// bounce rays fill whole packets too. A path's arithmetic and random numbers are those of tracing
// it alone (the four-lane code rounds as the scalar code does; a batch gives each sample what
// start, seek and next_* would), so a packet's result does not depend on its other paths.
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
  alignas(16) float eta_scale[kLanes];  // continue_path's eta_scale (Russian roulette inside glass)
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
  std::array<Vec2, kLanes>
      light_u;  // the point's numbers after the light choice (LightSet::choose)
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

/// power_heuristic (passes/shading.h) lane by lane.
F4 power_heuristic4(F4 pdf_a, F4 pdf_b) {
  const F4 a = pdf_a * pdf_a, b = pdf_b * pdf_b;
  return a > 0 ? (simd::is_finite(a) ? a / (a + b) : simd::splat(1.0f)) : simd::splat(0.0f);
}

void store_ray(float* ox, float* oy, float* oz, float* dx, float* dy, float* dz, size_t k,
               const Ray& r) {
  ox[k] = r.o.x, oy[k] = r.o.y, oz[k] = r.o.z;
  dx[k] = r.d.x, dy[k] = r.d.y, dz[k] = r.d.z;
}

}  // namespace

void path_li(const EstimatorContext& ctx, std::span<CameraSample> samples, Sampler& sampler,
             RayCounts& rays) {
  const Scene& scene = ctx.scene;
  const LightSet& lights = scene.lights();
  const RenderOptions& o = ctx.options;
  const Strategy strategy = o.strategy;
  const bool mis = strategy == Strategy::Mis;
  // Weight of emission found by a BSDF-sampled ray whose light-sampling density is pdf_light.
  auto bsdf_hit_weight = [strategy](float pdf_bsdf, float pdf_light) {
    if (strategy == Strategy::Bsdf) return 1.0f;
    if (strategy == Strategy::Light) return 0.0f;
    return power_heuristic(pdf_bsdf, pdf_light);
  };
  // Whether a path at a surface with BSDF b samples a light (next-event estimation).
  auto samples_light = [strategy](const Bsdf& b) {
    return !b.is_delta() && strategy != Strategy::Bsdf;
  };
  if (samples.size() > kLanes) throw std::invalid_argument("path_li: at most 16 samples at once");
  const size_t n = samples.size();

  // Path k's ray is lane k % 8 of packet k / 8 (Embree's layout; after tracing it holds the
  // hit); shadow rays likewise, packed densely into `dense` before tracing. This state lives in
  // one record per thread, set up once: Embree's fields that never change (tnear, mask, flags,
  // time), and finite values in every lane, so that the four-lane code never reads
  // uninitialised memory in lanes without a path.
  struct Lanes {
    std::array<RTCRayHit8, 2> rh;
    std::array<RTCRay8, 2> sr, dense;
    HitLanes hit;
    PathLanes path;
    StepLanes st;                         // (kept here, not zeroed again on every call)
    std::array<BounceNumbers, kLanes> u;  // the step's numbers, by active path
    Lanes() {
      std::memset(static_cast<void*>(this), 0, sizeof *this);
      for (RTCRay8* r : {&rh[0].ray, &rh[1].ray, &sr[0], &sr[1], &dense[0], &dense[1]})
        for (size_t l = 0; l < kPacket; ++l) {
          r->tfar[l] = kInf;
          r->mask[l] = ~0u;
        }
    }
  };
  thread_local Lanes lanes;
  auto& rh = lanes.rh;
  auto& sr = lanes.sr;
  auto& dense = lanes.dense;
  HitLanes& hit = lanes.hit;
  PathLanes& path = lanes.path;
  auto ray = [&](size_t k) -> RTCRay8& { return rh[k / kPacket].ray; };
  auto ray_dir = [&](size_t k) {
    const RTCRay8& r = ray(k);
    const size_t l = k % kPacket;
    return Vec3(r.dir_x[l], r.dir_y[l], r.dir_z[l]);
  };
  StepLanes& st = lanes.st;
  std::array<uint8_t, kLanes> sample_of;  // the sample path k traces (paths move as others end)
  alignas(16) float shadow_x[kLanes], shadow_y[kLanes],
      shadow_z[kLanes];  // the shadow rays' values
  for (size_t k = 0; k < n; ++k) {
    path.set_beta(k, Color(1.0f));
    path.eta_scale[k] = 1;
    path.prev_pdf[k] = path.prev_px[k] = path.prev_py[k] = path.prev_pz[k] = 0;
    sample_of[k] = static_cast<uint8_t>(k);
  }
  hit.valid = 0;
  static const BounceNumbers kNoNumbers;
  static const Color kNoColor;
  static const Light kNoLight;
  st.u.fill(&kNoNumbers);
  st.color.fill(&kNoColor);
  st.light.fill(&kNoLight);
  st.pmf.fill(0);
  st.light_u.fill(Vec2());
  uint32_t untraced = 0;  // camera rays to trace here, as coherent packets of 8 samples
  for (size_t k = 0; k < n; ++k) {
    const Ray& r = samples[k].ray;
    RTCRay8& q = ray(k);
    store_ray(q.org_x, q.org_y, q.org_z, q.dir_x, q.dir_y, q.dir_z, k % kPacket, r);
    q.tfar[k % kPacket] = r.tmax;
    if (!samples[k].traced)
      untraced |= 1u << k;
    else if (samples[k].hit)
      hit.set(k, *samples[k].hit);
    samples[k].radiance = Color();
  }
  for (size_t b = 0; b < 2; ++b)
    scene.intersect_lanes(rh[b], untraced >> (kPacket * b) & 0xffu, hit, /*coherent=*/true,
                          kPacket * b);
  uint32_t alive = (1u << n) - 1;
  path.prev_delta = alive;

  // The paths at other BSDFs (and at Lambertian ones whose light sample is not an area light)
  // take the one-path-at-a-time code, with their hit, shading, wo and throughput here (built
  // in place when needed: the four-lane code overwrites the lanes' rays and throughputs).
  struct OnePath {
    SurfaceHit hit;
    Shading sh;
    Vec3 wo;
    Color beta;
  };
  union OneSlot {
    OneSlot() {}
    OnePath p;
  };
  std::array<OneSlot, kLanes> one_slot;
  auto one_path = [&](size_t k, Vec3 wo) -> OnePath& {
    OnePath& q = one_slot[k].p;
    q.hit = hit.get(k);
    ::new (&q.sh) Shading(shade(scene, q.hit, wo));  // in place (see shade)
    q.wo = wo;
    q.beta = path.beta(k);
    return q;
  };
  std::array<size_t, kLanes> lane;
  std::array<SampleId, kLanes> ids;
  auto& u = lanes.u;

  for (int depth = 0;; ++depth) {
    // Emission found by the last step's rays; which paths go on, and by which code.
    uint32_t want =
        plays_roulette(depth, o.rr_depth, o.termination) ? BounceNumbers::kRoulette : 0u;
    uint32_t lambert = 0, other = 0;  // lanes at a Lambertian BSDF / at another one
    size_t active = 0;
    for (uint32_t live = alive; live != 0; live &= live - 1) {
      const size_t k = static_cast<size_t>(std::countr_zero(live));
      const uint32_t bit = 1u << k;
      Color& l = samples[sample_of[k]].radiance;
      const bool prev_delta = path.prev_delta & bit;
      if (!(hit.valid & bit)) {
        Color bg = scene.background();
        if (!is_black(bg)) {
          float w =
              prev_delta ? 1.0f : bsdf_hit_weight(path.prev_pdf[k], lights.pdf_li_environment());
          l += path.beta(k) * bg * w;
        }
        alive &= ~bit;
        continue;
      }
      const Vec3 wo = -ray_dir(k);
      const Vec3 ng(hit.ngx[k], hit.ngy[k], hit.ngz[k]);
      const Scene::ShadingMaterial& sm = scene.shading_material(hit.material[k]);
      if (const Color le = scene.emitted(hit.material[k], ng, wo); !is_black(le)) {
        const Vec3 p(hit.px[k], hit.py[k], hit.pz[k]);
        const Vec3 prev_p(path.prev_px[k], path.prev_py[k], path.prev_pz[k]);
        float w = prev_delta ? 1.0f
                             : bsdf_hit_weight(path.prev_pdf[k],
                                               lights.pdf_li_area(prev_p, hit.prim[k], p, ng));
        l += path.beta(k) * le * w;
      }
      if (depth >= o.max_depth) {
        alive &= ~bit;
        continue;
      }
      const bool textured = scene.textured(hit.material[k], hit.prim[k]);
      if (sm.bsdf.kind == MaterialKind::Lambertian) {
        if (textured) {
          st.textured[k] = scene.bsdf(hit.get(k)).color;
          st.color[k] = &st.textured[k];
        } else {
          st.color[k] = &sm.bsdf.color;
        }
        lambert |= bit;
        if (samples_light(sm.bsdf)) want |= BounceNumbers::kLight;
        want |= BounceNumbers::kDir;
      } else {
        const Bsdf& b = one_path(k, wo).sh.bsdf;
        if (samples_light(b)) want |= BounceNumbers::kLight;
        if (b.uses_lobe_choice()) want |= BounceNumbers::kLobe;
        if (b.uses_direction()) want |= BounceNumbers::kDir;
        other |= bit;
      }
      ids[active] = samples[sample_of[k]].id;
      lane[active++] = k;
    }
    if (active == 0) break;

    // The step's random numbers, drawn for all active paths at once: the groups some path reads
    // (a value is a pure function of sample and dimension: drawing one a path ignores changes
    // nothing).
    sampler.batch_bounce(std::span(ids.data(), active), dims::bounce(static_cast<uint32_t>(depth)),
                         u, want);

    // Light picks of the Lambertian paths: area lights go to the four-lane code, the others
    // (punctual, environment) to the one-path code.
    uint32_t area_nee = 0, one_nee = 0, shadows = 0, nexts = 0;
    for (size_t a = 0; a < active; ++a) {
      const size_t k = lane[a];
      const uint32_t bit = 1u << k;
      st.u[k] = &u[a];
      if (!(lambert & bit) || strategy == Strategy::Bsdf || lights.empty()) continue;
      const LightSet::Choice pick = lights.choose_nonempty(u[a].light_point);
      const Light& li = lights.lights()[pick.pick.index];
      if (li.kind != LightKind::Area) {
        one_path(k, -ray_dir(k));
        one_nee |= bit;
        continue;
      }
      st.light[k] = &li;
      st.pmf[k] = pick.pick.pmf;
      st.light_u[k] = pick.u;
      area_nee |= bit;
    }

    // Lambertian vertices, four lanes at a time: shade (turn the normals toward wo), sample an
    // area light (LightSet::sample_li, sample_direct_light), sample the cosine lobe and
    // continue (continue_path). Each line mirrors the scalar code it stands for. Stores go to
    // all four lanes: the other lanes' paths have ended, or the one-path code below replaces
    // what they get.
    for (size_t g = 0; g < kLanes; g += 4) {
      const uint32_t lam = lambert >> g & 0xfu;
      if (lam == 0) continue;
      const uint32_t nee = area_nee >> g & 0xfu;
      const V3 p = simd::load(hit.px + g, hit.py + g, hit.pz + g);
      const F4 err = simd::load(hit.err + g);
      const V3 hng = simd::load(hit.ngx + g, hit.ngy + g, hit.ngz + g);
      const V3 hns = simd::load(hit.nsx + g, hit.nsy + g, hit.nsz + g);
      RTCRay8& next = ray(g);  // lanes g..g+3 of one packet
      RTCRay8& shadow = sr[g / kPacket];
      const size_t l = g % kPacket;
      const V3 wo = simd::neg(simd::load(next.dir_x + l, next.dir_y + l, next.dir_z + l));
      const I4 flip = simd::dot(wo, hng) < 0;  // shade()
      const V3 ng = simd::select(flip, simd::neg(hng), hng);
      const simd::Frame4 frame(simd::select(flip, simd::neg(hns), hns));
      const V3 color = lanes4(st.color, g);
      const V3 beta = simd::load(path.beta_x + g, path.beta_y + g, path.beta_z + g);
      const V3 wo_l = frame.to_local(wo);
      const I4 wo_below = wo_l.z < 0;

      if (nee != 0) {
        // LightSet::sample_li on an area light.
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
        // sample_direct_light at a Lambertian BSDF (no transmission).
        ok &= ~simd::is_black(radiance) & (pdf > 0);
        ok &= ~(simd::dot(wi, ng) * simd::dot(wo, ng) < 0);
        const V3 wi_l = frame.to_local(wi);
        const F4 c = wo_below ? simd::neg(wi_l.z) : wi_l.z;
        const I4 front = c > 0;
        const V3 f = simd::select(front, color * (kInvPi * c), V3{});
        ok &= ~simd::is_black(f);
        const F4 w =
            mis ? power_heuristic4(pdf, front ? c * kInvPi : simd::splat(0.0f)) : simd::splat(1.0f);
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
        simd::store(shadow_x + g, shadow_y + g, shadow_z + g, beta * (f * radiance * (w / pdf)));
        shadows |= simd::bits_of(m) << g;
      }

      // Bsdf::sample (warp::cosine_hemisphere over warp::concentric_disc), then continue_path.
      const F4 a = 2.0f * lanes4(st.u, g, [](const BounceNumbers& n) { return n.dir.x; }) - 1.0f;
      const F4 b = 2.0f * lanes4(st.u, g, [](const BounceNumbers& n) { return n.dir.y; }) - 1.0f;
      const I4 centre = (a == 0) & (b == 0);
      const I4 side = simd::abs(a) > simd::abs(b);
      const F4 r = side ? a : b, rest = side ? b : a;
      const auto cs = warp::detail::cos_sin_quarter((kPi / 4) * (rest / r));
      const F4 dx = centre ? simd::splat(0.0f) : r * (side ? cs.c : cs.s);
      const F4 dy = centre ? simd::splat(0.0f) : r * (side ? cs.s : cs.c);
      const F4 z = simd::sqrt(simd::max(1.0f - dx * dx - dy * dy, simd::splat(0.0f)));
      const F4 pdf = z > 0 ? z * kInvPi : simd::splat(0.0f);
      I4 ok = pdf > 0;
      ok &= ~simd::is_black(color);
      const V3 wi = frame.to_world(V3{dx, dy, wo_below ? simd::neg(z) : z});
      ok &= simd::dot(wo, ng) * simd::dot(wi, ng) > 0;  // geometric_ok
      V3 nb = beta * color;
      if (depth + 1 >= o.rr_depth) {
        const F4 eta_scale = simd::load(path.eta_scale + g);  // (a Lambertian bounce keeps it)
        if (o.termination == Termination::Fractional) {
          ok &= simd::max_component(nb) * eta_scale >= o.fractional_threshold;
        } else {
          const F4 q = simd::min(simd::max_component(nb) * eta_scale, simd::splat(0.95f));
          ok &=
              (q > 0) & ~(lanes4(st.u, g, [](const BounceNumbers& n) { return n.roulette; }) >= q);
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
      nexts |= go;
    }

    // One path at a time: light samples at other BSDFs and of other lights, continuations at
    // other BSDFs. (After the four-lane code, whose stores to these lanes they replace.)
    for (size_t a = 0; a < active; ++a) {
      const size_t k = lane[a];
      const uint32_t bit = 1u << k;
      if (!((other | one_nee) & bit)) continue;
      const OnePath& q = one_slot[k].p;
      const Vec3 wo = q.wo;
      const Color beta = q.beta;
      if (samples_light(q.sh.bsdf)) {
        if (auto c = sample_direct_light(scene, q.hit, q.sh, wo, u[a].light_point, mis)) {
          RTCRay8& s = sr[k / kPacket];
          store_ray(s.org_x, s.org_y, s.org_z, s.dir_x, s.dir_y, s.dir_z, k % kPacket, c->shadow);
          s.tfar[k % kPacket] = c->shadow.tmax;
          const Color v = beta * c->value;
          shadow_x[k] = v.x, shadow_y[k] = v.y, shadow_z[k] = v.z;
          shadows |= bit;
        }
      }
      if (!(other & bit)) continue;
      const auto bs =
          q.sh.bsdf.sample(q.sh.frame.to_local(wo), u[a].lobe, u[a].dir, Transport::Radiance);
      auto next = continue_path(q.sh, wo, bs, u[a].roulette, depth, o.rr_depth, beta,
                                path.eta_scale[k], o.termination, o.fractional_threshold);
      if (!next) continue;
      path.set_beta(k, next->beta);
      path.eta_scale[k] = next->eta_scale;
      path.prev_delta = next->delta ? path.prev_delta | bit : path.prev_delta & ~bit;
      path.prev_pdf[k] = next->pdf;
      path.prev_px[k] = q.hit.p.x, path.prev_py[k] = q.hit.p.y, path.prev_pz[k] = q.hit.p.z;
      const Ray r = Scene::spawn(q.hit, next->wi);
      RTCRay8& q8 = ray(k);
      store_ray(q8.org_x, q8.org_y, q8.org_z, q8.dir_x, q8.dir_y, q8.dir_z, k % kPacket, r);
      q8.tfar[k % kPacket] = r.tmax;
      nexts |= bit;
    }

    // The shadow rays, packed into whole packets (dense lane j = the j-th path with one).
    if (shadows != 0) {
      rays.shadow += static_cast<uint64_t>(std::popcount(shadows));
      std::array<uint8_t, kLanes> from;
      size_t m = 0;
      for (uint32_t b = shadows; b != 0; b &= b - 1, ++m) {
        const size_t k = static_cast<size_t>(std::countr_zero(b));
        const RTCRay8& a = sr[k / kPacket];
        RTCRay8& d = dense[m / kPacket];
        const size_t i = k % kPacket, j = m % kPacket;
        d.org_x[j] = a.org_x[i], d.org_y[j] = a.org_y[i], d.org_z[j] = a.org_z[i];
        d.dir_x[j] = a.dir_x[i], d.dir_y[j] = a.dir_y[i], d.dir_z[j] = a.dir_z[i];
        d.tfar[j] = a.tfar[i];
        from[m] = static_cast<uint8_t>(k);
      }
      const uint32_t all = (1u << m) - 1;
      const uint32_t blocked = scene.occluded_lanes(dense[0], all & 0xffu) |
                               scene.occluded_lanes(dense[1], all >> kPacket) << kPacket;
      for (size_t j = 0; j < m; ++j) {
        if (blocked >> j & 1u) continue;
        const size_t k = from[j];
        samples[sample_of[k]].radiance += Color(shadow_x[k], shadow_y[k], shadow_z[k]);
      }
    }
    if (nexts == 0) break;
    rays.bounce += static_cast<uint64_t>(std::popcount(nexts));
    // The continuing paths move to the first lanes, in order, so that their rays fill whole
    // packets: path k's ray, throughput and last vertex go to lane `live`.
    size_t live = 0;
    uint32_t prev_delta = 0;
    for (uint32_t b = nexts; b != 0; b &= b - 1, ++live) {
      const size_t k = static_cast<size_t>(std::countr_zero(b));
      prev_delta |= (path.prev_delta >> k & 1u) << live;
      if (k == live) continue;
      const RTCRay8& a = ray(k);
      RTCRay8& d = ray(live);
      const size_t i = k % kPacket, j = live % kPacket;
      d.org_x[j] = a.org_x[i], d.org_y[j] = a.org_y[i], d.org_z[j] = a.org_z[i];
      d.dir_x[j] = a.dir_x[i], d.dir_y[j] = a.dir_y[i], d.dir_z[j] = a.dir_z[i];
      d.tfar[j] = a.tfar[i];
      path.set_beta(live, path.beta(k));
      path.eta_scale[live] = path.eta_scale[k];
      path.prev_pdf[live] = path.prev_pdf[k];
      path.prev_px[live] = path.prev_px[k], path.prev_py[live] = path.prev_py[k],
      path.prev_pz[live] = path.prev_pz[k];
      sample_of[live] = sample_of[k];
    }
    path.prev_delta = prev_delta;
    alive = (1u << live) - 1;
    for (size_t b = 0; b < 2; ++b)
      scene.intersect_lanes(rh[b], alive >> (kPacket * b) & 0xffu, hit, /*coherent=*/false,
                            kPacket * b);
  }
}

}  // namespace caustic
