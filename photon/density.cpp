#include "photon/density.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

namespace caustic {

Filter parse_filter(std::string_view name) {
  if (name == "box") return Filter::Box;
  if (name == "cone") return Filter::Cone;
  if (name == "gaussian") return Filter::Gaussian;
  throw std::invalid_argument("unknown filter '" + std::string(name) +
                              "' (expected box, cone or gaussian)");
}

namespace {

bool finite_vec(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

bool by_distance(const Neighbor& a, const Neighbor& b) {
  return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
}

/// 1 - exp(-beta), and the integral of the alpha = 1 Gaussian shape over the unit disc / pi:
/// int_0^1 [1 - (1 - e^{-beta u / 2}) / (1 - e^{-beta})] du, u = (d / r)^2.
struct GaussianConstants {
  double one_minus_e_beta, disc_mean, alpha;
  GaussianConstants() {
    double b = kGaussianBeta;
    one_minus_e_beta = 1 - std::exp(-b);
    disc_mean = 1 - (1 - (2 / b) * (1 - std::exp(-b / 2))) / one_minus_e_beta;
    alpha = 1 / disc_mean;
  }
};
const GaussianConstants& gaussian() {
  static const GaussianConstants c;
  return c;
}

/// The photon's surface normal turned to the side its light arrived from.
Vec3 side_normal(const Photon& p, Vec3 wi) {
  Vec3 np = p.surface_normal();
  return dot(np, wi) < 0 ? -np : np;
}

/// The rejection tests of the estimators without square roots: the photon arrived from
/// above n (dot(wi, n) > 0), and its normal turned to the side it arrived from has
/// cos(angle to n) >= threshold, i.e. dot(np, n) >= threshold |np|.
bool photon_compatible(const Photon& p, Vec3 n, float threshold) {
  Vec3 wi = p.direction.decode_unnormalized();
  if (!(dot(wi, n) > 0)) return false;
  if (threshold <= -1) return true;
  Vec3 np = p.normal_oct().decode_unnormalized();
  float c = dot(np, n);
  if (dot(np, wi) < 0) c = -c;
  float t2 = threshold * threshold * dot(np, np);
  return threshold >= 0 ? (c >= 0 && c * c >= t2) : (c >= 0 || c * c <= t2);
}

/// The k + 1 nearest accepted photons in the flattened metric, in one exact tree traversal:
/// rejection and flattening happen inside the search, and the flattened (k+1)-th distance
/// prunes it (flattened >= Euclidean, so pruning on it loses nothing). Kept sorted on
/// (dist2, index) by insertion in `buf` (capacity `need`).
class GatherCollector final : public PhotonCollector {
 public:
  GatherCollector(const PhotonMap& map, Vec3 x, Vec3 n, const EstimateOptions& o, float max2,
                  Neighbor* buf, size_t need)
      : map_(map),
        x_(x),
        n_(n),
        buf_(buf),
        need_(need),
        f2m1_(o.flatten * o.flatten - 1),
        threshold_(o.normal_threshold),
        reject_(photon_flags::kShadow | (o.exclude_direct ? photon_flags::kDirect : 0)) {
    worst2 = std::nextafter(max2, kInf);  // max_radius is inclusive
  }
  void add(uint32_t i, float d2) override {
    const Photon& p = map_[i];
    if (p.flags & reject_) return;
    float dn = dot(p.position - x_, n_);
    float df2 = d2 + f2m1_ * dn * dn;
    if (!(df2 < worst2)) return;
    if (!photon_compatible(p, n_, threshold_)) return;
    Neighbor nb{i, df2};
    size_t j = count < need_ ? count++ : need_ - 1;
    for (; j > 0 && by_distance(nb, buf_[j - 1]); --j) buf_[j] = buf_[j - 1];
    buf_[j] = nb;
    if (count == need_) worst2 = buf_[need_ - 1].dist2;
  }
  size_t count = 0;

 private:
  const PhotonMap& map_;
  Vec3 x_, n_;
  Neighbor* buf_;
  size_t need_;
  float f2m1_, threshold_;
  uint8_t reject_;
};

/// The K nearest photons whose stored normal faces n (dot >= threshold) and whose disc (squared
/// radius `radius2[index]`) contains the query point, nearest first (ties: lower index first).
template <size_t K>
class NearestCovering final : public PhotonCollector {
 public:
  NearestCovering(const PhotonMap& map, const std::vector<float>& radius2, Vec3 n, float threshold,
                  float max2)
      : map_(map), radius2_(radius2), n_(n), threshold_(threshold) {
    worst2 = std::nextafter(max2, kInf);
  }
  void add(uint32_t i, float d2) override {
    if (!(d2 <= radius2_[i])) return;
    if (!(dot(map_[i].surface_normal(), n_) >= threshold_)) return;
    size_t j = count < K ? count++ : K - 1;
    for (; j > 0 && (d2 < dist2[j - 1] || (d2 == dist2[j - 1] && i < best[j - 1])); --j) {
      best[j] = best[j - 1];
      dist2[j] = dist2[j - 1];
    }
    best[j] = i;
    dist2[j] = d2;
    if (count == K) worst2 = dist2.back();  // the tree reports only photons closer than worst2
  }
  std::array<uint32_t, K> best{};
  std::array<float, K> dist2{};
  size_t count = 0;

 private:
  const PhotonMap& map_;
  const std::vector<float>& radius2_;
  Vec3 n_;
  float threshold_;
};

}  // namespace

float gaussian_alpha() { return static_cast<float>(gaussian().alpha); }

namespace {

// The range rules of EstimateOptions; NaN fails each of them.
bool finite_positive(float x) { return x > 0 && std::isfinite(x); }
bool finite_at_least(float x, float lo) { return x >= lo && std::isfinite(x); }
bool within(float x, float lo, float hi) { return x >= lo && x <= hi; }
bool known_filter(Filter f) {
  return f == Filter::Box || f == Filter::Cone || f == Filter::Gaussian;
}

}  // namespace

void EstimateOptions::validate() const {
  // In order: the first rule broken names the error.
  const struct {
    bool ok;
    const char* problem;
  } rules[] = {
      {k >= 1, "k must be >= 1"},
      {k <= (size_t{1} << 30), "k too large"},
      {finite_positive(max_radius), "max_radius must be finite and > 0"},
      {finite_positive(max_radius * max_radius), "max_radius^2 must be a finite, normal float"},
      {finite_at_least(cone_k, 1), "cone_k must be >= 1"},
      {within(normal_threshold, -1, 1), "normal_threshold must be in [-1, 1]"},
      {finite_at_least(flatten, 1), "flatten must be >= 1"},
      {known_filter(filter), "unknown filter"},
  };
  for (const auto& rule : rules)
    if (!rule.ok) throw std::invalid_argument(std::string("EstimateOptions: ") + rule.problem);
}

float filter_weight(const EstimateOptions& o, float d2, float r2) {
  switch (o.filter) {
    case Filter::Box:
      return 1.0f;
    case Filter::Cone: {
      float t = std::sqrt(std::max(d2, 0.0f) / r2);  // d / r
      float w = std::max(1 - t / o.cone_k, 0.0f);
      return w / (1 - 2 / (3 * o.cone_k));
    }
    case Filter::Gaussian: {
      const GaussianConstants& g = gaussian();
      double u = std::min(std::max(d2, 0.0f) / r2, 1.0f);
      double w = 1 - (1 - std::exp(-kGaussianBeta * u / 2)) / g.one_minus_e_beta;
      return static_cast<float>(g.alpha * w);
    }
  }
  return 0;
}

GatherResult gather_photons(const PhotonMap& map, PhotonQuery& q, Vec3 x, Vec3 n,
                            const EstimateOptions& o) {
  o.validate();
  const float max2 = o.max_radius * o.max_radius;
  const float min_r = o.max_radius * kMinRadiusFraction;
  GatherResult res{{}, max2};
  float nl = length(n);
  if (map.empty() || !finite_vec(x) || !finite_vec(n) || !(nl > 0)) return res;
  n = n / nl;

  const size_t need = o.k + 1;  // the (k+1)-th photon fixes the radius and is not counted
  std::vector<Neighbor>& buf = q.scratch;
  buf.resize(need);  // capacity is kept: no allocation once warm
  GatherCollector c(map, x, n, o, max2, buf.data(), need);
  PhotonQuery::search(map, x, c);
  float r2;
  size_t used;
  if (c.count == need) {
    r2 = buf[o.k].dist2;
    used = o.k;
  } else {  // fewer than k + 1 photons within max_radius: all of them, over max_radius
    r2 = max2;
    used = c.count;
  }
  res.photons = std::span<const Neighbor>(buf.data(), used);
  res.radius2 = std::max(r2, min_r * min_r);
  return res;
}

Color irradiance_estimate(const PhotonMap& map, PhotonQuery& q, Vec3 x, Vec3 n,
                          const EstimateOptions& o) {
  GatherResult g = gather_photons(map, q, x, n, o);
  if (g.photons.empty()) return Color(0.0f);
  Color sum(0.0f);
  for (const Neighbor& nb : g.photons)
    sum += map[nb.index].power * filter_weight(o, nb.dist2, g.radius2);
  Color e = sum * (1.0f / (kPi * g.radius2));
  return is_finite(e) ? e : Color(0.0f);
}

Color radiance_estimate(const PhotonMap& map, PhotonQuery& q, Vec3 x, Vec3 n, Vec3 wo,
                        const Bsdf& bsdf, const Frame& frame, const EstimateOptions& o) {
  GatherResult g = gather_photons(map, q, x, n, o);
  if (g.photons.empty() || !finite_vec(wo)) return Color(0.0f);
  Vec3 wo_l = frame.to_local(wo);
  Color sum(0.0f);
  for (const Neighbor& nb : g.photons) {
    const Photon& p = map[nb.index];
    Vec3 wi_l = frame.to_local(p.incoming());
    Color f = bsdf.eval(wo_l, wi_l) / std::max(std::fabs(wi_l.z), kMinCos);
    sum += f * p.power * filter_weight(o, nb.dist2, g.radius2);
  }
  Color l = sum * (1.0f / (kPi * g.radius2));
  return is_finite(l) ? l : Color(0.0f);
}

RadiancePhotons RadiancePhotons::build(const PhotonMap& global, float fraction,
                                       const EstimateOptions& o) {
  o.validate();
  if (!(fraction > 0 && fraction <= 1))
    throw std::invalid_argument("RadiancePhotons: fraction must be in (0, 1]");
  RadiancePhotons rp;
  rp.max_radius_ = o.max_radius;
  rp.normal_threshold_ = o.normal_threshold;
  std::vector<Photon> chosen;
  const double f = fraction;
  for (size_t i = 0; i < global.size(); ++i)
    if (std::floor((i + 1) * f) > std::floor(i * f)) {
      Photon p = global[i];
      p.set_normal(side_normal(p, p.incoming()));
      chosen.push_back(p);
    }
  rp.map_ = PhotonMap(std::move(chosen));
  rp.e_.assign(rp.map_.size(), Color());
  rp.radius2_.assign(rp.map_.size(), 0.0f);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, rp.map_.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
        static thread_local PhotonQuery q;  // its buffers warm up after the first estimates
        for (size_t j = r.begin(); j != r.end(); ++j) {
          const Photon& p = rp.map_[j];
          GatherResult g = gather_photons(global, q, p.position, p.surface_normal(), o);
          Color sum;
          for (const Neighbor& nb : g.photons)
            sum += global[nb.index].power * filter_weight(o, nb.dist2, g.radius2);
          const Color e = sum * (1.0f / (kPi * g.radius2));
          rp.e_[j] = is_finite(e) ? e : Color();
          rp.radius2_[j] = g.radius2;
        }
      });
  return rp;
}

std::optional<uint32_t> RadiancePhotons::nearest(Vec3 x, Vec3 n) const {
  if (map_.empty()) return std::nullopt;
  NearestCovering<1> c(map_, radius2_, n, normal_threshold_, max_radius_ * max_radius_);
  PhotonQuery::search(map_, x, c);
  if (c.count == 0) return std::nullopt;
  return c.best[0];
}

RadiancePhotons::Nearest<RadiancePhotons::kVisibleCandidates> RadiancePhotons::nearest_candidates(
    Vec3 x, Vec3 n) const {
  if (map_.empty()) return {};
  NearestCovering<kVisibleCandidates> c(map_, radius2_, n, normal_threshold_,
                                        max_radius_ * max_radius_);
  PhotonQuery::search(map_, x, c);
  return {c.best, c.count};
}

std::optional<Color> RadiancePhotons::lookup(Vec3 x, Vec3 n) const {
  const std::optional<uint32_t> i = nearest(x, n);
  if (!i) return std::nullopt;
  return e_[*i];
}

}  // namespace caustic
