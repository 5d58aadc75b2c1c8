// Photon map benchmark: kD-tree build time, the index-type / leaf-size comparison, raw FLANN
// kNN against our kNN and the k = 50 radiance estimate on the same points and queries (1
// thread and all threads, in one run), and memory per stored photon.
//
// Point sets (scene-like: photons on the six inner faces of a unit box, light arriving from
// the inner hemisphere): "box" = uniform over the faces; "clustered" = half uniform, half in
// 24 tight Gaussian blobs (sigma 0.01) lying in the faces (caustic-like). Queries are
// uniform surface points of the box with the face normal.
//
// Index variants: "+copy" = FLANN's reordered copy of the positions (reorder = true), else
// positions are read in place from the photon records (32-byte stride); "Morton" = photons
// Morton-sorted only, "unsorted" = in generation order; neither = also stored in leaf order.
//
// usage: bench_photon_map [--quick]   (--quick: 100k photons only, fewer queries)
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <flann/flann.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "core/warp.h"
#include "photon/density.h"
#include "photon/photon_map.h"

using namespace caustic;

namespace {

struct SurfacePoint {
  Vec3 p, n;
};

SurfacePoint box_point(Pcg32& rng) {
  int face = static_cast<int>(rng.bounded(6));
  int axis = face / 2;
  float side = face % 2 ? 1.0f : 0.0f;
  Vec3 p(rng.next_float(), rng.next_float(), rng.next_float());
  p[axis] = side;
  Vec3 n(0.0f);
  n[axis] = side > 0 ? -1.0f : 1.0f;  // inward
  return {p, n};
}

Photon photon_at(Pcg32& rng, SurfacePoint s, float power) {
  Photon ph;
  ph.position = s.p;
  ph.power = Color(power);
  ph.direction = Oct16::encode(Frame(s.n).to_world(warp::cosine_hemisphere(rng.next_2d())));
  ph.set_normal(s.n);
  ph.flags = rng.next_float() < 0.4f ? photon_flags::kDirect : 0;
  return ph;
}

std::vector<Photon> make_set(size_t n, bool clustered, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<SurfacePoint> blobs;
  for (int i = 0; i < 24; ++i) blobs.push_back(box_point(rng));
  auto gauss = [&] {
    float u1 = std::max(rng.next_float(), 1e-7f), u2 = rng.next_float();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  };
  std::vector<Photon> v;
  v.reserve(n);
  float power = 1.0f / n;
  for (size_t i = 0; i < n; ++i) {
    if (clustered && (i & 1)) {
      SurfacePoint b = blobs[rng.bounded(24)];
      Frame f(b.n);
      Vec3 p = b.p + f.s * (0.01f * gauss()) + f.t * (0.01f * gauss());
      for (int a = 0; a < 3; ++a) p[a] = clamp(p[a], 0.0f, 1.0f);
      v.push_back(photon_at(rng, {p, b.n}, power));
    } else {
      v.push_back(photon_at(rng, box_point(rng), power));
    }
  }
  return v;
}

std::vector<SurfacePoint> make_queries(size_t n, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<SurfacePoint> q(n);
  for (auto& s : q) s = box_point(rng);
  return q;
}

/// CPU seconds of the calling thread: other processes on this shared machine do not count.
double thread_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/// Queries per second of body(range) over all queries: with threads == 1 on the calling
/// thread, timed by its CPU clock; otherwise in a TBB arena of `threads`, by the wall clock.
/// The best of `reps` runs (timings vary up to 2x between runs here).
template <typename Body>
double qps(int threads, size_t n, Body body, int reps = 3) {
  double best = kInf;
  if (threads == 1) {
    for (int rep = 0; rep < reps; ++rep) {
      double t0 = thread_seconds();
      for (size_t b = 0; b < n; b += 256) body(tbb::blocked_range<size_t>(b, std::min(n, b + 256)));
      best = std::min(best, thread_seconds() - t0);
    }
    return n / best;
  }
  tbb::task_arena arena(threads);
  for (int rep = 0; rep < reps + 2; ++rep) {  // wall clock: two more chances of a quiet moment
    arena.execute([&] {
      Timer t;
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), body);
      best = std::min(best, t.seconds());
    });
  }
  return n / best;
}

/// Best of 3 wall-clock seconds of f().
template <typename F>
double best_seconds(F f) {
  double best = kInf;
  for (int rep = 0; rep < 3; ++rep) {
    Timer t;
    f();
    best = std::min(best, t.seconds());
  }
  return best;
}

std::atomic<uint64_t> g_sink{0};

double our_knn_qps(const PhotonMap& map, const std::vector<SurfacePoint>& qs, int threads, size_t k,
                   int reps = 3) {
  return qps(
      threads, qs.size(),
      [&](const tbb::blocked_range<size_t>& r) {
        PhotonQuery q;
        uint64_t s = 0;
        for (size_t i = r.begin(); i != r.end(); ++i) s += q.knn(map, qs[i].p, k, 0.1f).size();
        g_sink += s;
      },
      reps);
}

double estimate_qps(const PhotonMap& map, const std::vector<SurfacePoint>& qs, int threads,
                    const EstimateOptions& o, int reps = 3) {
  Bsdf bsdf;
  return qps(
      threads, qs.size(),
      [&](const tbb::blocked_range<size_t>& r) {
        PhotonQuery q;
        float s = 0;
        for (size_t i = r.begin(); i != r.end(); ++i) {
          Frame f(qs[i].n);
          s += radiance_estimate(map, q, qs[i].p, qs[i].n, qs[i].n, bsdf, f, o).x;
        }
        g_sink += static_cast<uint64_t>(s);
      },
      reps);
}

/// FLANN's own API: flann::Index over the same points (in place, 32-byte stride), batched
/// knnSearch on blocks of queries, sorted results.
struct RawFlann {
  std::unique_ptr<flann::Index<flann::L2_3D<float>>> index;
  double build_s = 0;
  RawFlann(const PhotonMap& map, int leaf) {
    auto ph = map.photons();
    flann::Matrix<float> pts(const_cast<float*>(&ph[0].position.x), ph.size(), 3, sizeof(Photon));
    Timer t;
    index = std::make_unique<flann::Index<flann::L2_3D<float>>>(
        pts, flann::KDTreeSingleIndexParams(leaf));
    index->buildIndex();
    build_s = t.seconds();
  }
  double qps_knn(const std::vector<SurfacePoint>& qs, int threads, size_t k) {
    return qps(threads, qs.size(), [&](const tbb::blocked_range<size_t>& r) {
      size_t n = r.size();
      std::vector<float> qbuf(n * 3), dbuf(n * k);
      std::vector<size_t> ibuf(n * k);
      for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) qbuf[i * 3 + a] = qs[r.begin() + i].p[a];
      flann::Matrix<float> qm(qbuf.data(), n, 3), dm(dbuf.data(), n, k);
      flann::Matrix<size_t> im(ibuf.data(), n, k);
      flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
      g_sink += index->knnSearch(qm, im, dm, k, sp);
    });
  }
};

struct Config {
  std::string name;
  PhotonMapOptions o;
};

}  // namespace

int main(int argc, char** argv) {
  bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int all = static_cast<int>(std::thread::hardware_concurrency());
  const size_t nq = quick ? 20000 : 100000;
  std::vector<SurfacePoint> queries = make_queries(nq, 7);
  EstimateOptions est;
  est.k = 50;
  est.max_radius = 0.1f;
  std::printf("bench_photon_map: %d hardware threads, %zu queries, k = %zu\n\n", all, nq, est.k);

  // ---- index type and leaf size, on 1M (or 100k) box photons, 1 thread
  size_t big = quick ? 100000 : 1000000;
  std::vector<Photon> box_big = make_set(big, false, 1);
  std::vector<SurfacePoint> q_small(queries.begin(), queries.begin() + nq / 2);
  std::vector<Config> configs;
  using K = PhotonIndexKind;
  for (int leaf : {8, 16, 24, 32, 48, 64})
    for (bool copy : {false, true})
      configs.push_back({"single leaf " + std::to_string(leaf) + (copy ? " +copy" : ""),
                         {K::SingleTree, leaf, copy, true, true}});
  configs.push_back({"single leaf 48 +copy, Morton", {K::SingleTree, 48, true, true, false}});
  configs.push_back({"single leaf 48, Morton", {K::SingleTree, 48, false, true, false}});
  configs.push_back({"single leaf 48 +copy, unsorted", {K::SingleTree, 48, true, false, false}});
  configs.push_back({"single leaf 48, unsorted", {K::SingleTree, 48, false, false, false}});
  configs.push_back({"KDTreeIndex (1 tree)", {K::RandomTree, 1, false, true, false}});
  std::printf(
      "Index comparison: %zu box photons, %zu queries, 1 thread (CPU time), best of 5 "
      "interleaved rounds\n",
      big, q_small.size());
  std::vector<PhotonMap> maps(configs.size());
  std::vector<double> build(configs.size()), knn(configs.size(), 0), estq(configs.size(), 0);
  for (size_t c = 0; c < configs.size(); ++c)
    build[c] = best_seconds([&] { maps[c] = PhotonMap(box_big, configs[c].o); });
  for (int round = 0; round < 5; ++round)
    for (size_t c = 0; c < configs.size(); ++c) {
      knn[c] = std::max(knn[c], our_knn_qps(maps[c], q_small, 1, 50, 1));
      estq[c] = std::max(estq[c], estimate_qps(maps[c], q_small, 1, est, 1));
    }
  std::printf("%-32s %9s %12s %12s %10s\n", "index", "build s", "kNN50 q/s", "estimate q/s",
              "B/photon");
  for (size_t c = 0; c < configs.size(); ++c)
    std::printf("%-32s %9.3f %12.0f %12.0f %10.1f\n", configs[c].name.c_str(), build[c], knn[c],
                estq[c], sizeof(Photon) + double(maps[c].index_bytes()) / maps[c].size());
  maps.clear();

  // ---- build time, throughput against raw FLANN, memory (the default options)
  PhotonMapOptions def;
  std::printf(
      "\nDefault map (single tree, leaf %d, copy %d, Morton %d, leaf order %d) against raw FLANN "
      "(flann::Index, KDTreeSingleIndex, same leaf, its default position copy, batched "
      "knnSearch)\n",
      def.leaf_size, def.reorder, def.morton_sort, def.leaf_order);
  std::printf("%-10s %8s %7s %8s %8s %3s %11s %11s %11s %8s\n", "set", "photons", "build s",
              "flann s", "B/photon", "thr", "raw q/s", "our kNN q/s", "est q/s", "est/raw");
  for (size_t n : quick ? std::vector<size_t>{100000} : std::vector<size_t>{100000, 1000000}) {
    for (bool cl : {false, true}) {
      std::vector<Photon> v = make_set(n, cl, 2);
      PhotonMap map;
      double build = best_seconds([&] { map = PhotonMap(v); });  // includes the Morton sort
      RawFlann raw(map, def.leaf_size);
      double bpp = sizeof(Photon) + double(map.index_bytes()) / map.size();
      for (int th : {1, all}) {
        double r = raw.qps_knn(queries, th, 50);
        double k = our_knn_qps(map, queries, th, 50);
        double e = estimate_qps(map, queries, th, est);
        std::printf("%-10s %8zu %7.3f %8.3f %8.1f %3d %11.0f %11.0f %11.0f %8.2f\n",
                    cl ? "clustered" : "box", n, build, raw.build_s, bpp, th, r, k, e, e / r);
        std::fflush(stdout);
      }
    }
  }

  // ---- radiance photons: build, lookup, and the leaf size for nearest-one queries
  {
    std::vector<Photon> v = make_set(big, false, 3);
    PhotonMap global(std::move(v));
    RadiancePhotons rp;
    Timer t;
    rp = RadiancePhotons::build(global, 0.25f, est);
    double build_s = t.seconds();
    std::printf(
        "\nRadiance photons from %zu box photons (fraction 0.25, k = %zu): %zu built in %.3f s "
        "(%d threads)\n",
        big, est.k, rp.size(), build_s, all);
    for (int th : {1, all}) {
      double l = qps(th, queries.size(), [&](const tbb::blocked_range<size_t>& r) {
        PhotonQuery q;
        float s = 0;
        for (size_t i = r.begin(); i != r.end(); ++i)
          s += rp.lookup(queries[i].p, queries[i].n).value_or(Color()).x;
        g_sink += static_cast<uint64_t>(s);
      });
      std::printf("  lookup, %d thread(s): %.0f q/s\n", th, l);
    }
    std::printf("  nearest-one kNN on the radiance photons, 1 thread, by leaf size:");
    auto rph = rp.map().photons();
    for (int leaf : {4, 8, 16, 32}) {
      PhotonMapOptions o;
      o.leaf_size = leaf;
      PhotonMap m(std::vector<Photon>(rph.begin(), rph.end()), o);
      std::printf(" leaf %d %.0f q/s;", leaf, our_knn_qps(m, queries, 1, 1));
    }
    std::printf("\n");
  }
  return g_sink.load() == 42 ? 1 : 0;
}
