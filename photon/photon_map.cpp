#include "photon/photon_map.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <flann/flann.hpp>

namespace caustic::detail {

/// Squared L2 in 3D with the same arithmetic as caustic::distance2. A distinct type, so the
/// findNeighbors specialisation below concerns our index only.
struct PhotonL2 {
  typedef bool is_kdtree_distance;
  typedef float ElementType;
  typedef float ResultType;
  template <typename It1, typename It2>
  float operator()(It1 a, It2 b, size_t /*size*/, float /*worst*/ = -1) const {
    float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return dx * dx + dy * dy + dz * dz;
  }
  template <typename U, typename V>
  float accum_dist(const U& a, const V& b, int) const {
    return (a - b) * (a - b);
  }
};

/// SearchParams::max_neighbors value (unused by FLANN's findNeighbors) asking the
/// specialisation below to report the tree's point order (leaf by leaf) instead of searching.
inline constexpr int kLeafOrderProbe = -7;

}  // namespace caustic::detail

// FLANN 1.9.2's KDTreeSingleIndex::findNeighbors allocates a std::vector of veclen floats
// on every query. This explicit specialisation (a member of the class, so it reaches the
// private search) does the same exact search with a per-thread buffer instead: queries then
// allocate nothing. It also answers the leaf-order probe (see kLeafOrderProbe), so that the
// map can store its photons in the tree's leaf order. It must precede every use of
// KDTreeSingleIndex<PhotonL2>; only this file uses that type. We never remove points, so the
// removed-points branch is not needed.
namespace flann {
template <>
void KDTreeSingleIndex<caustic::detail::PhotonL2>::findNeighbors(ResultSet<float>& result,
                                                                 const float* vec,
                                                                 const SearchParams& params) const {
  if (params.max_neighbors == caustic::detail::kLeafOrderProbe) {
    for (size_t i = 0; i < size_; ++i) result.addPoint(0.0f, static_cast<size_t>(vind_[i]));
    return;
  }
  thread_local std::vector<float> dists;
  dists.assign(veclen_, 0.0f);
  float distsq = computeInitialDistances(vec, dists);
  searchLevel<false>(result, vec, root_node_, distsq, dists, 1 + params.eps);
}
}  // namespace flann

namespace caustic {

using detail::PhotonL2;

struct PhotonMap::Index {
  std::unique_ptr<flann::NNIndex<PhotonL2>> nn;
  size_t extra_bytes = 0;  // FLANN's point-pointer array and the reordered copy
};

namespace {

/// Spreads the low 21 bits of v so that there are two zero bits between consecutive bits.
uint64_t spread3(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

void morton_sort(std::vector<Photon>& photons, const Bounds& b) {
  const size_t n = photons.size();
  Vec3 ext = b.extent();
  float e = std::max(max_component(ext), 1e-30f);
  float scale = 2097151.0f / e;  // 21 bits per axis over the largest extent
  std::vector<std::pair<uint64_t, uint32_t>> keys(n);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          Vec3 q = (photons[i].position - b.lo) * scale;
          auto c = [](float f) { return static_cast<uint64_t>(clamp(f, 0.0f, 2097151.0f)); };
          keys[i] = {spread3(c(q.x)) | spread3(c(q.y)) << 1 | spread3(c(q.z)) << 2,
                     static_cast<uint32_t>(i)};
        }
      });
  tbb::parallel_sort(keys.begin(), keys.end());
  std::vector<Photon> sorted(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i != r.end(); ++i)
                        sorted[i] = photons[keys[i].second];
                    });
  photons.swap(sorted);
}

/// k nearest within a squared limit, kept sorted on (dist2, index) by insertion from the
/// end (the tree visits near leaves first, so late arrivals usually stop near the end).
class KnnCollector final : public flann::ResultSet<float> {
 public:
  KnnCollector(Neighbor* buf, size_t k, float limit2) : buf_(buf), k_(k), worst_(limit2) {}
  bool full() const override { return n_ == k_; }
  float worstDist() const override { return worst_; }
  void addPoint(float d, size_t i) override {
    if (!(d < worst_)) return;  // KDTreeIndex calls this for every leaf it reaches
    Neighbor nb{static_cast<uint32_t>(i), d};
    size_t j = n_ < k_ ? n_++ : k_ - 1;
    for (; j > 0 && less(nb, buf_[j - 1]); --j) buf_[j] = buf_[j - 1];
    buf_[j] = nb;
    if (n_ == k_) worst_ = buf_[k_ - 1].dist2;
  }
  size_t count() const { return n_; }
  static bool less(const Neighbor& a, const Neighbor& b) {
    return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
  }

 private:
  Neighbor* buf_;
  size_t k_, n_ = 0;
  float worst_;
};

/// Every point with dist2 <= r2.
class RadiusCollector final : public flann::ResultSet<float> {
 public:
  RadiusCollector(std::vector<Neighbor>& out, float r2)
      : out_(out), r2_(r2), worst_(std::nextafter(r2, kInf)) {}
  bool full() const override { return true; }
  float worstDist() const override { return worst_; }
  void addPoint(float d, size_t i) override {
    if (d <= r2_) out_.push_back({static_cast<uint32_t>(i), d});
  }

 private:
  std::vector<Neighbor>& out_;
  float r2_, worst_;
};

/// Collects the leaf-order probe's indices.
class OrderCollector final : public flann::ResultSet<float> {
 public:
  explicit OrderCollector(std::vector<uint32_t>& out) : out_(out) {}
  bool full() const override { return false; }
  float worstDist() const override { return kInf; }
  void addPoint(float, size_t i) override { out_.push_back(static_cast<uint32_t>(i)); }

 private:
  std::vector<uint32_t>& out_;
};

/// Adapter from FLANN's result-set interface to a PhotonCollector.
class CollectorAdapter final : public flann::ResultSet<float> {
 public:
  explicit CollectorAdapter(PhotonCollector& c) : c_(c) {}
  bool full() const override { return true; }
  float worstDist() const override { return c_.worst2; }
  void addPoint(float d, size_t i) override {
    if (d < c_.worst2) c_.add(static_cast<uint32_t>(i), d);
  }

 private:
  PhotonCollector& c_;
};

const flann::SearchParams& exact_params() {
  static const flann::SearchParams p(flann::FLANN_CHECKS_UNLIMITED, 0.0f, false);
  return p;
}

bool finite_point(Vec3 p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

}  // namespace

PhotonMap::PhotonMap() = default;
PhotonMap::PhotonMap(PhotonMap&&) noexcept = default;
PhotonMap& PhotonMap::operator=(PhotonMap&&) noexcept = default;
PhotonMap::~PhotonMap() = default;

PhotonMap::PhotonMap(std::vector<Photon> photons, const PhotonMapOptions& options)
    : photons_(std::move(photons)), options_(options) {
  if (photons_.size() > 0xffffffffULL) throw std::length_error("PhotonMap: more than 2^32 photons");
  // Photons with a non-finite position would poison the tree's bounding boxes: drop them.
  std::erase_if(photons_, [](const Photon& p) { return !finite_point(p.position); });
  for (const Photon& p : photons_) bounds_.expand(p.position);
  if (photons_.empty()) return;
  if (options_.morton_sort) morton_sort(photons_, bounds_);

  auto build = [&] {
    // Positions are read in place: the first 12 bytes of each 32-byte record.
    flann::Matrix<float> points(&photons_[0].position.x, photons_.size(), 3, sizeof(Photon));
    index_ = std::make_unique<Index>();
    size_t n = photons_.size();
    if (options_.kind == PhotonIndexKind::SingleTree) {
      flann::KDTreeSingleIndexParams params(std::max(options_.leaf_size, 1), options_.reorder);
      index_->nn = std::make_unique<flann::KDTreeSingleIndex<PhotonL2>>(points, params);
      index_->extra_bytes = n * sizeof(float*) + (options_.reorder ? n * 3 * sizeof(float) : 0);
    } else {
      flann::KDTreeIndexParams params(1);
      index_->nn = std::make_unique<flann::KDTreeIndex<PhotonL2>>(points, params);
      index_->extra_bytes = n * sizeof(float*);
    }
    index_->nn->buildIndex();
  };
  build();
  if (options_.leaf_order && options_.kind == PhotonIndexKind::SingleTree) {
    // Store the photons in the tree's leaf order and build again: the splits depend only on
    // the point set, so the tree is the same and each leaf's photons are now contiguous.
    std::vector<uint32_t> order;
    order.reserve(photons_.size());
    OrderCollector probe(order);
    flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED);
    params.max_neighbors = detail::kLeafOrderProbe;
    Vec3 origin(0.0f);
    index_->nn->findNeighbors(probe, &origin.x, params);
    if (order.size() == photons_.size()) {
      std::vector<Photon> sorted(photons_.size());
      for (size_t i = 0; i < order.size(); ++i) sorted[i] = photons_[order[i]];
      photons_.swap(sorted);
      build();
    }
  }
}

size_t PhotonMap::index_bytes() const {
  if (!index_) return 0;
  return static_cast<size_t>(index_->nn->usedMemory()) + index_->extra_bytes;
}

void PhotonQuery::search(const PhotonMap& map, Vec3 p, PhotonCollector& collector) {
  if (map.empty() || !finite_point(p)) return;
  CollectorAdapter set(collector);
  map.index_->nn->findNeighbors(set, &p.x, exact_params());
}

std::span<const Neighbor> PhotonQuery::knn(const PhotonMap& map, Vec3 p, size_t k,
                                           float max_radius) {
  result_.clear();
  float r2 = max_radius >= 0 ? max_radius * max_radius : -1;
  k = std::min(k, map.size());
  if (k == 0 || !finite_point(p) || !(r2 >= 0)) return {};
  result_.resize(k);  // capacity is kept: no allocation once warm
  KnnCollector set(result_.data(), k, std::nextafter(r2, kInf));
  map.index_->nn->findNeighbors(set, &p.x, exact_params());
  result_.resize(set.count());  // sorted by insertion
  return result_;
}

std::span<const Neighbor> PhotonQuery::radius(const PhotonMap& map, Vec3 p, float radius) {
  result_.clear();
  float r2 = radius >= 0 ? radius * radius : -1;
  if (map.empty() || !finite_point(p) || !(r2 >= 0)) return {};
  RadiusCollector set(result_, r2);
  map.index_->nn->findNeighbors(set, &p.x, exact_params());
  std::sort(result_.begin(), result_.end(), KnnCollector::less);
  return result_;
}

}  // namespace caustic
