// Lights: emissive triangles (area lights), point, spot and directional lights, and the
// constant environment. All are chosen in proportion to their power, for both light
// sampling (next-event estimation) and emission (light tracing, photons).
#pragma once

#include <optional>
#include <vector>

#include "core/distribution.h"
#include "core/scene_data.h"
#include "core/warp.h"

namespace caustic {

struct TriangleData;

enum class LightKind : uint8_t { Area, Point, Spot, Directional, Environment };

struct Light {
  LightKind kind = LightKind::Point;
  uint32_t triangle = 0;               // Area: index into the scene's triangles
  Vec3 position;                       // Point/Spot
  Vec3 direction;                      // Spot/Directional: the direction light travels
  Color radiance;                      // Area: Le; Environment: L
  Color intensity;                     // Point/Spot: W/sr; Directional: irradiance W/m^2
  float cos_inner = 1, cos_outer = 0;  // Spot
  Color power;                         // total emitted power, W
  float p_error = 0;                   // Area: floating-point error bound of points sampled on it
  // Area: the triangle (p1 = p0 + e1, p2 = p0 + e2), its unit normal and its area, copied
  // from the scene's TriangleData so that light sampling and emission read one record.
  Vec3 p0, e1, e2, ng;
  float area = 0;
};

/// Light arriving at a reference point from a sampled point on a light.
struct LightSample {
  Vec3 wi;                  // unit direction from the reference point toward the light
  float dist = 0;           // distance to the light point (infinite for directional/environment)
  Vec3 p_light;             // the point on the light (for shadow rays); meaningless at infinity
  Vec3 n_light;             // area lights: the light's normal at p_light (zero for others)
  float p_light_error = 0;  // area lights: floating-point error bound of p_light
  Color li;                 // radiance (area, env) or irradiance-like term (punctual) arriving
  float pdf = 0;            // solid-angle density incl. the light choice; discrete for delta lights
  bool delta = false;
};

/// A ray leaving a light, for light tracing and photon emission.
struct EmissionSample {
  Ray ray;
  Vec3 n;             // surface normal at the origin (area lights), else the ray direction
  Color weight;       // Le * |cos| / (pdf_choice * pdf_pos * pdf_dir): flux carried by the ray
  Color le;           // radiance (area) or intensity (point/spot) along the ray
  float pdf_pos = 0;  // area density of the origin, incl. the light choice
  float pdf_dir = 0;  // solid-angle density of the direction
  bool delta_pos = false;
  uint32_t light = 0;
};

class LightSet {
 public:
  LightSet(const SceneData& data, const std::vector<TriangleData>& tris, Bounds bounds);

  const std::vector<Light>& lights() const { return lights_; }
  bool empty() const { return choice_.empty(); }
  Color total_power() const { return total_power_; }
  /// Index of the area light of a triangle, or -1.
  int area_light_of(uint32_t triangle) const;

  /// The light sample_li(p, u) samples, its choice probability, and the u the point on it is
  /// drawn with: u.x picks the light and is reused, rescaled to [0, 1) within the pick (so a
  /// stratified u stays stratified over each light, as a whole mesh light is in Mitsuba).
  /// nullopt: no light to sample.
  struct Choice {
    AliasTable::Pick pick;
    Vec2 u;
  };
  std::optional<Choice> choose(Vec2 u) const {
    if (empty()) return std::nullopt;
    return choose_nonempty(u);
  }
  /// choose() for a caller that has checked !empty() (no optional: the path tracer's hot loop,
  /// where the optional's round trip through the stack stalled store forwarding).
  Choice choose_nonempty(Vec2 u) const {
    const AliasTable::Reused r = pick_.sample_reuse(u.x);
    return Choice{r.pick, {r.u, u.y}};
  }
  /// A light and a point or direction on it seen from p, both from u (see choose). Inline for
  /// area lights (every path vertex of most scenes samples one).
  std::optional<LightSample> sample_li(Vec3 p, Vec2 u_light) const {
    const auto chosen = choose(u_light);
    if (!chosen) return std::nullopt;
    const AliasTable::Pick pick = chosen->pick;
    const Vec2 u = chosen->u;
    const Light& l = lights_[pick.index];
    if (l.kind != LightKind::Area) return sample_li_other(l, pick.pmf, p, u);
    const Vec2 b = warp::uniform_triangle(u);
    const Vec3 pl = l.p0 + l.e1 * b.y + l.e2 * (1 - b.x - b.y);
    const Vec3 d = pl - p;
    const float d2 = length_squared(d);
    if (!(d2 > 0)) return std::nullopt;
    const float dist = std::sqrt(d2);
    const Vec3 wi = d / dist;
    const float cos_l = -dot(l.ng, wi);
    if (cos_l <= 0) return std::nullopt;  // back face: area lights emit from the front only
    LightSample s;
    s.wi = wi;
    s.dist = dist;
    s.p_light = pl;
    s.n_light = l.ng;
    s.p_light_error = l.p_error;
    s.li = l.radiance;
    s.pdf = pick.pmf * d2 / (cos_l * l.area);
    return s;
  }
  /// Density per square metre, incl. the choice, with which sample_le (and sample_li, before
  /// its conversion to solid angle) picks a point on the area light of `triangle`; 0 if none.
  float pdf_area_point(uint32_t triangle) const;
  /// Density (solid angle, incl. choice) with which sample_li picks the point `p_light` on
  /// the area light of `triangle` (normal n_light) from reference point p.
  float pdf_li_area(Vec3 p, uint32_t triangle, Vec3 p_light, Vec3 n_light) const;
  /// Density with which sample_li picks direction wi toward the environment.
  float pdf_li_environment() const;

  std::optional<EmissionSample> sample_le(float u_choice, Vec2 u_pos, Vec2 u_dir) const;

  /// Spot attenuation (glTF's smooth falloff, squared ramp) for cosine c to the axis.
  static float spot_falloff(const Light& l, float c);
  /// Environment and directional lights emit from a disc of this radius around the centre
  /// (sample_le's origin density there is the choice's probability / (pi radius^2)).
  float emission_radius() const { return radius_; }

 private:
  /// sample_li for the other kinds of light, with choice probability pmf.
  std::optional<LightSample> sample_li_other(const Light& l, float pmf, Vec3 p, Vec2 u) const;

  std::vector<Light> lights_;
  std::vector<int> area_of_triangle_;
  Distribution1D choice_;  // by power: pmf() and emission (photons keep the CDF's order)
  AliasTable pick_;        // the same probabilities, O(1): next-event estimation
  Color total_power_;
  Vec3 center_;
  float radius_ = 1;
};

}  // namespace caustic
