#include "photon/shadow_vote.h"

#include <algorithm>
#include <cmath>

namespace caustic {
namespace {

/// The k nearest shadow-map photons within max2 whose surface faces n and that arrived from
/// n's side, kept sorted by (dist2, index).
class ShadowCollector final : public PhotonCollector {
 public:
  static constexpr size_t kMaxK = 64;
  ShadowCollector(const PhotonMap& map, Vec3 n, size_t k, float max2)
      : map_(map), n_(n), need_(std::clamp<size_t>(k, 1, kMaxK)) {
    worst2 = std::nextafter(max2, kInf);
  }
  void add(uint32_t i, float d2) override {
    const Photon& p = map_[i];
    Vec3 wi = p.direction.decode_unnormalized();
    if (!(dot(wi, n_) > 0)) return;
    Vec3 np = p.surface_normal();
    if (dot(np, wi) < 0) np = -np;
    if (!(dot(np, n_) >= 0.9f)) return;
    Neighbor nb{i, d2};
    size_t j = count < need_ ? count++ : need_ - 1;
    for (; j > 0 && (nb.dist2 < buf[j - 1].dist2 ||
                     (nb.dist2 == buf[j - 1].dist2 && nb.index < buf[j - 1].index));
         --j)
      buf[j] = buf[j - 1];
    buf[j] = nb;
    if (count == need_) worst2 = buf[need_ - 1].dist2;
  }
  size_t count = 0;
  Neighbor buf[kMaxK];

 private:
  const PhotonMap& map_;
  Vec3 n_;
  size_t need_;
};

}  // namespace

ShadowVote shadow_vote(const PhotonMap& shadow_map, Vec3 p, Vec3 n, uint32_t k, float max_radius) {
  if (shadow_map.empty()) return ShadowVote::Undecided;
  ShadowCollector c(shadow_map, n, k, max_radius * max_radius);
  PhotonQuery::search(shadow_map, p, c);
  bool lit = false, dark = false;
  for (size_t i = 0; i < c.count; ++i) {
    uint8_t f = shadow_map[c.buf[i].index].flags;
    lit = lit || (f & photon_flags::kLit);
    dark = dark || (f & photon_flags::kShadow);
  }
  if (lit && !dark) return ShadowVote::Lit;
  if (dark && !lit) return ShadowVote::Shadowed;
  return ShadowVote::Undecided;
}

}  // namespace caustic
