#include "core/lights.h"

#include <cmath>

#include "core/scene.h"
#include "core/warp.h"

namespace caustic {

namespace {

float scalar_power(Color c) { return average(c); }

Color spot_power(Color intensity, float cos_inner, float cos_outer) {
  // Integral over the sphere of the squared linear ramp between the cones, plus the full cone.
  float full = 2 * kPi * (1 - cos_inner);
  float ramp = 2 * kPi * (cos_inner - cos_outer) / 3;
  return intensity * (full + ramp);
}

}  // namespace

float LightSet::spot_falloff(const Light& l, float c) {
  if (c >= l.cos_inner) return 1.0f;
  if (c <= l.cos_outer) return 0.0f;
  float t = (c - l.cos_outer) / std::max(l.cos_inner - l.cos_outer, 1e-6f);
  return t * t;
}

LightSet::LightSet(const SceneData& data, const std::vector<TriangleData>& tris, Bounds bounds) {
  center_ = bounds.empty() ? Vec3() : bounds.center();
  radius_ = bounds.empty() ? 1.0f : std::max(0.5f * length(bounds.extent()), 1e-6f);
  area_of_triangle_.assign(tris.size(), -1);
  for (uint32_t i = 0; i < tris.size(); ++i) {
    const Material& m = data.materials[tris[i].material];
    if (!m.is_emissive() || tris[i].area <= 0) continue;
    Light l;
    l.kind = LightKind::Area;
    l.triangle = i;
    l.radiance = m.emission;
    l.power = m.emission * (kPi * tris[i].area);
    const TriangleData& t = tris[i];
    l.p0 = t.p0;
    l.e1 = t.e1;
    l.e2 = t.e2;
    l.ng = t.ng;
    l.area = t.area;
    l.p_error = max_component(vabs(t.p0) + vabs(t.e1) + vabs(t.e2)) *
                (8 * std::numeric_limits<float>::epsilon());
    area_of_triangle_[i] = static_cast<int>(lights_.size());
    lights_.push_back(l);
  }
  for (const PunctualLight& p : data.lights) {
    Light l;
    l.position = p.position;
    l.direction = normalize(p.direction);
    l.intensity = p.intensity;
    switch (p.kind) {
      case PunctualKind::Point:
        l.kind = LightKind::Point;
        l.power = p.intensity * (4 * kPi);
        break;
      case PunctualKind::Spot:
        l.kind = LightKind::Spot;
        l.cos_outer = std::cos(clamp(p.outer_cone, 0.0f, kPi / 2));
        l.cos_inner = std::max(std::cos(clamp(p.inner_cone, 0.0f, kPi / 2)), l.cos_outer);
        l.power = spot_power(p.intensity, l.cos_inner, l.cos_outer);
        break;
      case PunctualKind::Directional:
        l.kind = LightKind::Directional;
        l.power = p.intensity * (kPi * radius_ * radius_);
        break;
    }
    lights_.push_back(l);
  }
  if (!is_black(data.background)) {
    Light l;
    l.kind = LightKind::Environment;
    l.radiance = data.background;
    l.power = data.background * (4 * kPi * kPi * radius_ * radius_);
    lights_.push_back(l);
  }
  std::vector<double> w;
  for (const Light& l : lights_) {
    w.push_back(scalar_power(l.power));
    total_power_ += l.power;
  }
  choice_ = Distribution1D(w);
  pick_ = AliasTable(w);
}

int LightSet::area_light_of(uint32_t triangle) const {
  return triangle < area_of_triangle_.size() ? area_of_triangle_[triangle] : -1;
}

std::optional<LightSample> LightSet::sample_li_other(const Light& l, float pmf, Vec3 p,
                                                     Vec2 u) const {
  LightSample s;
  switch (l.kind) {
    case LightKind::Area:  // inline in lights.h
      break;
    case LightKind::Point:
    case LightKind::Spot: {
      Vec3 d = l.position - p;
      float d2 = length_squared(d);
      if (!(d2 > 0)) return std::nullopt;
      float dist = std::sqrt(d2);
      s.wi = d / dist;
      s.dist = dist;
      s.p_light = l.position;
      float f = l.kind == LightKind::Spot ? spot_falloff(l, dot(-s.wi, l.direction)) : 1.0f;
      if (f <= 0) return std::nullopt;
      s.li = l.intensity * (f / d2);
      s.pdf = pmf;
      s.delta = true;
      return s;
    }
    case LightKind::Directional:
      s.wi = -l.direction;
      s.dist = kInf;
      s.li = l.intensity;
      s.pdf = pmf;
      s.delta = true;
      return s;
    case LightKind::Environment:
      s.wi = warp::uniform_sphere(u);
      s.dist = kInf;
      s.li = l.radiance;
      s.pdf = pmf * warp::uniform_sphere_pdf(s.wi);
      return s;
  }
  return std::nullopt;
}

float LightSet::pdf_li_area(Vec3 p, uint32_t triangle, Vec3 p_light, Vec3 n_light) const {
  int li = area_light_of(triangle);
  if (li < 0) return 0;
  Vec3 d = p_light - p;
  float d2 = length_squared(d);
  float cos_l = -dot(n_light, d) / std::sqrt(d2);
  if (!(cos_l > 0)) return 0;
  return choice_.pmf(li) * d2 / (cos_l * lights_[li].area);
}

float LightSet::pdf_area_point(uint32_t triangle) const {
  const int li = area_light_of(triangle);
  if (li < 0) return 0;
  return choice_.pmf(li) / lights_[li].area;
}

float LightSet::pdf_li_environment() const {
  if (lights_.empty() || lights_.back().kind != LightKind::Environment) return 0;
  return choice_.pmf(static_cast<uint32_t>(lights_.size() - 1)) * warp::uniform_sphere_pdf({});
}

std::optional<EmissionSample> LightSet::sample_le(float u_choice, Vec2 u_pos, Vec2 u_dir) const {
  if (choice_.empty()) return std::nullopt;
  auto pick = choice_.sample(u_choice);
  const Light& l = lights_[pick.index];
  EmissionSample e;
  e.light = pick.index;
  switch (l.kind) {
    case LightKind::Area: {
      Vec2 b = warp::uniform_triangle(u_pos);
      Vec3 pl = l.p0 + l.e1 * b.y + l.e2 * (1 - b.x - b.y);
      Vec3 local = warp::cosine_hemisphere(u_dir);
      if (local.z <= 0) return std::nullopt;
      Vec3 w = Frame(l.ng).to_world(local);
      Vec3 err(l.p_error);

      e.ray = {offset_ray_origin(pl, err, l.ng, w), w, kInf};
      e.n = l.ng;
      e.pdf_pos = pick.pmf / l.area;
      e.pdf_dir = warp::cosine_hemisphere_pdf(local);
      e.le = l.radiance;
      e.weight = l.radiance * (kPi * l.area / pick.pmf);
      return e;
    }
    case LightKind::Point: {
      Vec3 w = warp::uniform_sphere(u_dir);
      e.ray = {l.position, w, kInf};
      e.n = w;
      e.pdf_pos = pick.pmf;
      e.delta_pos = true;
      e.pdf_dir = warp::uniform_sphere_pdf(w);
      e.le = l.intensity;
      e.weight = l.intensity * (4 * kPi / pick.pmf);
      return e;
    }
    case LightKind::Spot: {
      Vec3 local = warp::uniform_cone(u_dir, l.cos_outer);
      Vec3 w = Frame(l.direction).to_world(local);
      float f = spot_falloff(l, local.z);
      e.ray = {l.position, w, kInf};
      e.n = w;
      e.pdf_pos = pick.pmf;
      e.delta_pos = true;
      e.pdf_dir = warp::uniform_cone_pdf(local, l.cos_outer);
      e.le = l.intensity * f;
      if (!(e.pdf_dir > 0)) return std::nullopt;
      e.weight = e.le / (pick.pmf * e.pdf_dir);
      return e;
    }
    case LightKind::Directional:
    case LightKind::Environment: {
      Vec3 w = l.kind == LightKind::Directional ? l.direction : warp::uniform_sphere(u_dir);
      Frame f(w);
      Vec2 d = warp::concentric_disc(u_pos);
      Vec3 o = center_ - w * radius_ + (f.s * d.x + f.t * d.y) * radius_;
      float area = kPi * radius_ * radius_;
      e.ray = {o, w, kInf};
      e.n = w;
      e.pdf_pos = pick.pmf / area;
      if (l.kind == LightKind::Directional) {
        e.pdf_dir = 1;
        e.le = l.intensity;
        e.weight = l.intensity * (area / pick.pmf);
      } else {
        e.pdf_dir = warp::uniform_sphere_pdf(w);
        e.le = l.radiance;
        e.weight = l.radiance * (area * 4 * kPi / pick.pmf);
      }
      return e;
    }
  }
  return std::nullopt;
}

}  // namespace caustic
