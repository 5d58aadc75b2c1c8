// Bidirectional subpaths, shared by bdpt, vcm and mlt: the light and camera random walks,
// their vertices with the partial MIS quantities of Georgiev's recursive formulation
// ("Implementing Vertex Connection and Merging", 2012), and every strategy that joins them:
//   s = 0      the camera path finds emission (an emitter or the background);
//   s = 1      next-event estimation at a camera vertex;
//   s, t >= 2  a camera vertex connected to a vertex of its light path (one shadow ray);
//   t = 1      a light vertex connected to the camera and splatted where it projects (the
//              emission point of an area light too: (s, t) = (1, 1));
//   merging    (vcm) a camera vertex with the light vertices within the merging radius.
// s counts light vertices, t camera vertices (the camera itself is one); a path of s + t
// vertices has s + t - 2 scattering events. Every contribution is weighted by the power
// heuristic over all the strategies that could have made its path, in O(1) per connection from
// three numbers kept at each subpath vertex (d_vcm, d_vc, d_vm; docs/bidirectional.md derives
// them). Ideal specular vertices are never connected or merged. Walks end by the shared
// Russian roulette (core/roulette.h: radiance_roulette for the camera path,
// importance_roulette for the light path) or at --max-depth.
//
// Dimensions (docs/sampling.md): camera bounce k uses dims::bounce(2k) (its light sample, BSDF
// sample and roulette); the light path's emission uses dims::bounce(1) and its bounce k (at
// its k-th surface vertex) dims::bounce(2k + 1).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/sampler.h"
#include "core/scene.h"
#include "passes/estimators.h"
#include "passes/pass.h"

namespace caustic {

/// The partial MIS quantities of a subpath at its last vertex (Georgiev's dVCM, dVC, dVM), in
/// double: a long chain of near-specular glossy bounces multiplies large ratios.
struct SubpathMis {
  double vcm = 0, vc = 0, vm = 0;
};

/// A non-specular vertex of a light subpath, kept for connections and merging.
struct LightVertex {
  Vec3 p;
  float p_error = 0;  // isotropic error bound of p
  Vec3 ng;            // geometric normal, turned as Shading turns it
  Vec3 ns;            // shading normal, turned likewise (the frame is Frame(ns))
  Vec3 wo;            // unit direction toward the previous vertex
  Color beta;         // the light path's flux arriving here (importance transport)
  Bsdf bsdf;
  SubpathMis mis;
  int depth = 0;  // surface vertices of the light path up to this one (1: the first hit)
};

class LightVertexGrid;

/// Most connections of one camera vertex to its light path's vertices: beyond it a systematic
/// sample of this many stands for them all (passes/bidir.cpp, connect_light_path). It keeps a
/// sample's cost linear in the path lengths (in a closed room of albedo a both are about
/// 1 / (1 - a) long); on the Cornell boxes 4 against 16 left the MSE unchanged within its noise
/// and saved 8-10 % of the time (docs/bidirectional.md).
inline constexpr int kMaxConnections = 4;
/// Most merges (each with its visibility ray) of one camera vertex: beyond it a systematic
/// sample of this many stands for all the light vertices found (passes/bidir.cpp, merge).
inline constexpr int kMaxMerges = 4;

/// What the strategies need to know of a render: scene, camera, depth limits, which
/// strategies run and how merging and connection weigh against each other.
struct BidirSetup {
  BidirSetup(const Scene& s, const PerspectiveCamera& c, int max_depth_ = kMaxPathDepth,
             int rr_depth_ = 3)
      : scene(s), camera(c), max_depth(max_depth_), rr_depth(rr_depth_) {}
  const Scene& scene;
  const PerspectiveCamera& camera;
  int max_depth = kMaxPathDepth;  // scattering events per path
  int rr_depth = 3;
  bool connect = true;       // s = 1, t = 1 and s, t >= 2 (bdpt; vcm's vcm and bpt modes)
  bool merge = false;        // vertex merging (vcm's vcm, ppm and bpm modes)
  bool merge_first = false;  // ppm: merge at the first non-specular camera vertex, no MIS
  double vm_factor = 0;      // power-heuristic term of merging against one connection
  double vc_factor = 0;      // ... and of one connection against merging
  float radius = 0;          // merging radius, metres
  double merge_scale = 0;    // 1 / (pi radius^2 light paths)
  const LightVertexGrid* grid = nullptr;  // the iteration's light vertices (merging)
  /// Per area light (LightSet order), up to three other area lights that share an edge with
  /// it, lie in its plane and emit the same radiance (-1: none): a pixel's footprint inside
  /// their union is inside the emitter (the emitter seen directly; set_neighbours).
  std::vector<std::array<int, 3>> neighbours;
  /// Fills `neighbours` from the scene's lights.
  void set_neighbours();
  /// Sets vm_factor, vc_factor, radius and merge_scale for `light_paths` light paths merged
  /// within `r` (eta = pi r^2 light_paths).
  void set_merging(float r, double light_paths);
};

/// Receives every contribution with and without its MIS weight (bdpt's strategy images):
/// `pixel` is y * width + x of where it lands.
class StrategySink {
 public:
  virtual void add(int s, int t, uint32_t pixel, Color unweighted, float weight) = 0;

 protected:
  ~StrategySink() = default;
};

/// Traces the light subpath of the sampler's current sample (its dimensions as above),
/// appends its non-specular vertices to `vertices` (when the setup connects or merges) and,
/// when it connects, its t = 1 connections to `splats`.
void trace_light_path(const BidirSetup& b, Sampler& sampler, std::vector<LightVertex>& vertices,
                      std::vector<Splat>& splats, RayCounts& rays, StrategySink* sink = nullptr);

/// Traces the camera subpath of `ray` (not yet traced; the camera ray is the caller's to count)
/// with the sampler's current sample, joins it to `light_path` (this sample's light subpath,
/// vertices in order of depth) and, when merging, to the grid. Returns the radiance it brings
/// to its own pixel, `pixel`.
Color trace_camera_path(const BidirSetup& b, const Ray& ray, Sampler& sampler,
                        std::span<const LightVertex> light_path, uint32_t pixel, RayCounts& rays,
                        StrategySink* sink = nullptr);

/// One bdpt sample: the light subpath, then the camera subpath through raster position
/// `raster`; the radiance of its pixel `pixel` and the light path's splats (appended). `scratch`
/// holds the light vertices.
Color bdpt_sample(const BidirSetup& b, Sampler& sampler, Vec2 raster, uint32_t pixel,
                  std::vector<LightVertex>& scratch, std::vector<Splat>& splats, RayCounts& rays,
                  StrategySink* sink = nullptr);

}  // namespace caustic
