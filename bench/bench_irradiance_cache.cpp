// Irradiance cache throughput: insert seconds (with and without neighbour clamping) and
// lookups per second through the octree and by scanning every record, measured in the same
// run, for 10k and 100k records. Records lie on the six inner faces of the unit cube (a
// stratified grid per face, inward normals, radii 7.5 x the grid spacing x [0.7, 1.4]
// log-uniform, so at the default accuracy a = 0.2 a point sees a few records); queries are
// uniform points on the faces with the face normal.
//
// usage: bench_irradiance_cache [--records N[,N...]] [--queries Q] [--accuracy A] [--seed S]
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/rng.h"
#include "passes/irradiance_cache.h"

using namespace caustic;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Point on face f (0..5) of the unit cube from (u, v), with its inward normal.
void face_point(int f, float u, float v, Vec3& p, Vec3& n) {
  int axis = f / 2;
  bool hi = f % 2;
  float c = hi ? 1.0f : 0.0f;
  Vec3 q;
  q[axis] = c;
  q[(axis + 1) % 3] = u;
  q[(axis + 2) % 3] = v;
  p = q;
  n = Vec3(0.0f);
  n[axis] = hi ? -1.0f : 1.0f;
}

std::vector<CacheRecord> make_records(size_t count, float accuracy, Pcg32& rng) {
  std::vector<CacheRecord> out;
  size_t per_face = (count + 5) / 6;
  int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(per_face)))));
  float spacing = 1.0f / side;
  for (int f = 0; f < 6; ++f) {
    for (int i = 0; i < side * side && out.size() < count; ++i) {
      if (static_cast<size_t>(i) >= per_face) break;
      CacheRecord r;
      float u = (i % side + rng.next_float()) * spacing,
            v = (i / side + rng.next_float()) * spacing;
      face_point(f, u, v, r.p, r.n);
      r.r = 1.5f * spacing / accuracy * std::pow(2.0f, rng.next_float() - 0.5f);  // x [0.7, 1.4]
      r.e = Color(1 + rng.next_float(), 1 + rng.next_float(), 1 + rng.next_float());
      for (int a = 0; a < 3; ++a) {
        r.grad_t[a] = Color(0.1f * (rng.next_float() - 0.5f));
        r.grad_r[a] = Color(0.1f * (rng.next_float() - 0.5f));
      }
      out.push_back(r);
    }
  }
  // Shuffle (deterministically) so that insertion order is not spatially coherent, as in a
  // renderer that inserts batches from tiles all over the image.
  for (size_t i = out.size(); i > 1; --i)
    std::swap(out[i - 1], out[rng.bounded(static_cast<uint32_t>(i))]);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<size_t> counts = {10000, 100000};
  size_t queries = 200000;
  float accuracy = 0.2f;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_irradiance_cache: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--records") {
      counts.clear();
      std::string list = value();
      for (size_t pos = 0; pos < list.size();) {
        size_t comma = list.find(',', pos);
        counts.push_back(std::strtoull(list.substr(pos, comma - pos).c_str(), nullptr, 10));
        pos = comma == std::string::npos ? list.size() : comma + 1;
      }
    } else if (a == "--queries") {
      queries = std::strtoull(value().c_str(), nullptr, 10);
    } else if (a == "--accuracy") {
      accuracy = std::strtof(value().c_str(), nullptr);
    } else if (a == "--seed") {
      seed = std::strtoull(value().c_str(), nullptr, 10);
    } else {
      std::fprintf(stderr,
                   "usage: bench_irradiance_cache [--records N[,N...]] [--queries Q] [--accuracy "
                   "A] [--seed S]\n");
      return 2;
    }
  }
  Bounds bounds;
  bounds.expand(Vec3(0.0f));
  bounds.expand(Vec3(1.0f));
  std::printf(
      "irradiance cache, records on the faces of the unit cube, accuracy %.3g, %zu queries\n",
      accuracy, queries);
  std::printf("%9s %10s %10s %8s %9s %13s %13s %13s %7s %8s\n", "records", "insert s", "no-clamp s",
              "shrunk", "covered", "octree /s", "scan /s", "octree MT /s", "ratio", "agree");
  for (size_t count : counts) {
    Pcg32 rng(seed, count);
    auto recs = make_records(count, accuracy, rng);
    CacheOptions o;
    o.accuracy = accuracy;
    const size_t batch = 1024;
    // Insert, with neighbour clamping (the default) and without.
    IrradianceCache cache(bounds, o);
    double t0 = now();
    for (size_t i = 0; i < recs.size(); i += batch)
      cache.insert(std::span(recs).subspan(i, std::min(batch, recs.size() - i)));
    double insert_s = now() - t0;
    CacheOptions off = o;
    off.neighbor_clamping = false;
    IrradianceCache plain(bounds, off);
    t0 = now();
    for (size_t i = 0; i < recs.size(); i += batch)
      plain.insert(std::span(recs).subspan(i, std::min(batch, recs.size() - i)));
    double plain_s = now() - t0;
    size_t shrunk = 0;
    for (size_t i = 0; i < recs.size(); ++i) shrunk += cache.records()[i].r < recs[i].r;

    std::vector<Vec3> qp(queries), qn(queries);
    for (size_t q = 0; q < queries; ++q)
      face_point(static_cast<int>(rng.bounded(6)), rng.next_float(), rng.next_float(), qp[q],
                 qn[q]);

    // Octree, one thread.
    std::vector<std::optional<Color>> tree(queries);
    t0 = now();
    for (size_t q = 0; q < queries; ++q) tree[q] = cache.interpolate(qp[q], qn[q]);
    double tree_s = now() - t0;
    size_t covered = 0;
    for (auto& e : tree) covered += e.has_value();
    // Octree, all threads.
    std::vector<std::optional<Color>> mt(queries);
    t0 = now();
    tbb::parallel_for(size_t(0), queries,
                      [&](size_t q) { mt[q] = cache.interpolate(qp[q], qn[q]); });
    double mt_s = now() - t0;
    // Scan: a prefix of the same queries, sized to about 2e8 record tests.
    size_t scan_queries =
        std::max<size_t>(200, std::min(queries, static_cast<size_t>(2e8 / count)));
    size_t agree = 0;
    t0 = now();
    std::vector<std::optional<Color>> scan(scan_queries);
    for (size_t q = 0; q < scan_queries; ++q) scan[q] = cache.interpolate_scan(qp[q], qn[q]);
    double scan_s = now() - t0;
    for (size_t q = 0; q < scan_queries; ++q) {
      bool same = scan[q].has_value() == tree[q].has_value();
      if (same && scan[q]) same = length(*scan[q] - *tree[q]) <= 1e-5f * length(*scan[q]);
      agree += same;
    }
    double tree_rate = queries / tree_s, scan_rate = scan_queries / scan_s,
           mt_rate = queries / mt_s;
    std::printf("%9zu %10.3f %10.3f %7.1f%% %8.1f%% %13.4g %13.4g %13.4g %7.0f %7zu/%zu\n", count,
                insert_s, plain_s, 100.0 * shrunk / count, 100.0 * covered / queries, tree_rate,
                scan_rate, mt_rate, tree_rate / scan_rate, agree, scan_queries);
  }
  return 0;
}
